"""The README's Python example runs as printed: it decodes the VLP-16 capture into 52 frames and
localizes the KITTI scan 95 at place 94 within 0.5 m of its ground truth."""

from __future__ import annotations

import os
import pathlib
import re
import subprocess
import sys

import numpy as np

README = pathlib.Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_example_prints_what_it_says(shared, tmp_path):
    root = shared("real-scans/kitti00-start/frame_ids.txt").parents[2]
    shared("real/veloview-vlp16/vlp-16-test-90deg-1-50-frames.pcap")
    code = re.search(r"```python\n(.*?)```", README.read_text(), re.S).group(1)
    code = code.replace("../shared/data/", f"{root}/")
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                            text=True, env=os.environ.copy())
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0] == "52 13860"
    status, place, rest = lines[1].split(" ", 2)
    assert (status, place) == ("localized", "94")
    estimate, truth = (np.array(v.split(), dtype=float) for v in re.findall(r"\[([^\]]*)\]", rest))
    assert np.linalg.norm(estimate - truth) < 0.5
