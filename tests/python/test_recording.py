"""ishot.Localizer on recorded static scans of the simulator's tiny scenario, against an ISHOT-C
map (calibrated intensity) with a fitted voting model: the same pose bits as `ishot localize`
on the recording, the mount found beside the scan, and points refused for a map that needs the
per-beam LUT."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ishot


@pytest.fixture(scope="module")
def localizer(tiny_map):
    return ishot.Localizer(str(tiny_map / "map.ishotdb"), str(tiny_map / "model.yaml"),
                           str(tiny_map / "intensity.yaml"), time_budget_ms=0, threads=2)


@pytest.mark.parametrize("scan_set", ["gator", "pole"])
def test_a_recorded_scan_gives_the_clis_pose_bits(tiny_map, localizer, ishot_cli, scan_set):
    scan = tiny_map / "test" / scan_set / "scan_000.pcap"
    cli = ishot_cli("localize", "--db", tiny_map / "map.ishotdb", "--model",
                    tiny_map / "model.yaml", "--intensity", tiny_map / "intensity.yaml",
                    "--time-budget-ms", "0", "--threads", "2", "--json", scan, check=False)
    assert cli.returncode == 0, cli.stdout + cli.stderr  # both localize on seed 3 (measured)
    expected = json.loads(cli.stdout)
    result = localizer.localize(scan)  # the mount beside the scan, as the CLI finds it
    for key in ("success", "status", "pose", "place_id", "probability", "icp_residual"):
        assert result[key] == expected[key], key
    assert result["success"]
    truth = np.loadtxt(scan.parent / "ground_truth.csv", delimiter=",", skiprows=1, ndmin=2)
    assert np.linalg.norm(result["T_map_base"][:3, 3] - truth[0, 1:4]) < 0.1  # measured 1-3 cm


def test_an_ishot_c_map_refuses_points_without_the_lut(localizer, tiny_map):
    with pytest.raises(ishot.InputError, match="intensity applies to recordings"):
        localizer.localize(np.zeros((100, 4), dtype=np.float32))
    with pytest.raises(ishot.InputError, match="ISHOT-C"):
        ishot.Localizer(str(tiny_map / "map.ishotdb"))  # no --intensity for a calibrated map
