"""The robust search's population calls spread over a Dask cluster.

`hdcad optimize --robust --scheduler ADDRESS` hands the search a ClusterEvaluator:
each call of its sample model (evaluate_samples, or FirstOrderSamples over a face)
on designs x common samples is split by designs into chunks, one task each, and
gathered back in order, so the search sees one machine's numbers (to their last
digits, which depend on how many designs share a call: hdcad/MODEL.md 9).
The design, the sample and the model are sent to the workers once.
"""

from __future__ import annotations

import numpy as np

from ..model.tolerance import SampleEvaluation, evaluate_samples
from .run import RETRIES

#: Chunks per worker of one call (a little more than one, so a slow worker does not hold up the call).
CHUNKS_PER_WORKER = 2


def _evaluate(model, design, X, deviations, theta_step_deg, sections):
    return model(design, X, deviations, theta_step_deg, sections)


class ClusterEvaluator:
    """A sample model, model(design, X, deviations, step, sections) -> SampleEvaluation, on the cluster of a Dask
    client."""

    def __init__(self, client, model=evaluate_samples, sent: dict | None = None):
        self.client = client
        self.model = model
        self._sent = {} if sent is None else sent  # id of an object sent -> (the object, its future on the workers)
        self.tasks = 0

    def of(self, model) -> ClusterEvaluator:
        """The same cluster evaluating another sample model; what was sent stays on the workers."""
        return ClusterEvaluator(self.client, model, self._sent)

    def _on_workers(self, value):
        key = id(value)
        if key not in self._sent:
            self._sent[key] = (value, self.client.scatter(value, broadcast=True))
        return self._sent[key][1]

    def __call__(self, design, X, deviations, theta_step_deg, sections=None) -> SampleEvaluation:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        workers = max(1, len(self.client.scheduler_info()["workers"]))
        chunks = np.array_split(X, min(len(X), CHUNKS_PER_WORKER * workers))
        design_f, deviations_f = self._on_workers(design), self._on_workers(deviations)
        futures = [self.client.submit(_evaluate, self._on_workers(self.model), design_f, chunk, deviations_f, theta_step_deg, sections,
                                      pure=False, retries=RETRIES) for chunk in chunks]  # fmt: skip
        self.tasks += len(futures)
        parts = self.client.gather(futures)
        return SampleEvaluation(*(np.concatenate([getattr(p, f) for p in parts]) for f in SampleEvaluation._fields))
