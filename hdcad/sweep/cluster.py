"""The robust search's population calls spread over a Dask cluster.

`hdcad optimize --robust --scheduler ADDRESS` hands the search a ClusterEvaluator
in place of evaluate_samples: each call (designs x common samples) is split by
designs into chunks, one task each, and gathered back in order, so the search
sees the same numbers as on one machine. The design and the sample are sent to
the workers once.
"""

from __future__ import annotations

import numpy as np

from ..model.tolerance import SampleEvaluation, evaluate_samples
from .run import RETRIES

#: Chunks per worker of one call (a little more than one, so a slow worker does not hold up the call).
CHUNKS_PER_WORKER = 2


class ClusterEvaluator:
    """evaluate_samples(design, X, deviations, step, sections) on the cluster of a Dask client."""

    def __init__(self, client):
        self.client = client
        self._sent = {}  # id of a design or sample -> (the object, its future on the workers)
        self.tasks = 0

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
        futures = [self.client.submit(evaluate_samples, design_f, chunk, deviations_f, theta_step_deg, sections,
                                      pure=False, retries=RETRIES) for chunk in chunks]  # fmt: skip
        self.tasks += len(futures)
        parts = self.client.gather(futures)
        return SampleEvaluation(*(np.concatenate([getattr(p, f) for p in parts]) for f in SampleEvaluation._fields))
