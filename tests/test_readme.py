"""Every Python example of the README runs, in order, as a user would paste it."""

import os
import re

from conftest import ROOT


def test_readme_python_examples_run(capsys):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 3
    namespace: dict = {}
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        for block in blocks:
            exec(compile(block, "README.md", "exec"), namespace)
    finally:
        os.chdir(cwd)
    printed = capsys.readouterr().out.splitlines()
    best = namespace["best"]
    assert best.analysis["feasible"] is True and namespace["workplane"].val().isValid()
    assert printed[0] == f"{namespace['drive'].geometry.ra1} {namespace['drive'].geometry.b}"  # what the user sees
    assert printed[3] == f"{best.analysis['feasible']} {best.sizes.face_width}" == "True 12.0"
    assert namespace["best"].sizes.face_width == 12.0
    assert namespace["pair"].volume > 1.99 * namespace["cams"].part.volume
