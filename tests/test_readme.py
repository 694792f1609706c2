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
    printed = capsys.readouterr().out
    assert "True" in printed  # the drive from keywords is feasible, the Workplane's solid valid
    assert namespace["best"].sizes.face_width == 12.0
    assert namespace["pair"].volume > 1.99 * namespace["cams"].part.volume
