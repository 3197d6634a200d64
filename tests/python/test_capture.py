"""ishot.decode and ishot.info on a real VLP-16 capture (VeloView's sample): the counts and
values VeloView gives for it (real/veloview-vlp16/vlp-16.test), and the same values as the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ishot

CAPTURE = "real/veloview-vlp16/vlp-16-test-90deg-1-50-frames.pcap"
CALIBRATION = "real/veloview-vlp16/VLP-16.xml"  # the unit's table, as VeloView decoded it


@pytest.fixture(scope="module")
def frames(shared):
    return ishot.decode(shared(CAPTURE), calibration=shared(CALIBRATION))


def test_decode_gives_veloviews_frames_and_points(frames):
    assert len(frames) == 52
    assert [len(frames[i]) for i in (0, 2, 16, 51)] == [5736, 13898, 13860, 274]
    assert [f.index for f in frames] == list(range(52))
    assert frames[16].dtype.names == ("x", "y", "z", "intensity", "ring", "azimuth_cdeg",
                                      "t_ns", "return")
    # VeloView's frame: x_vv = -y, y_vv = x (ours is x forward, y left).
    for i, (x_vv, y_vv, z, intensity) in ((0, (0.0801272, 6.04037, -1.61865, 4)),
                                          (13859, (-0.0094354, 4.91462, 1.31687, 29))):
        p = frames[16][i]
        assert -p["y"] == pytest.approx(x_vv, abs=1e-4)
        assert p["x"] == pytest.approx(y_vv, abs=1e-4)
        assert p["z"] == pytest.approx(z, abs=1e-4)
        assert p["intensity"] == intensity


def test_decode_has_the_values_of_the_cli_csv(frames, shared, ishot_cli, tmp_path):
    ishot_cli("decode", shared(CAPTURE), "--calibration", shared(CALIBRATION), "--out", tmp_path,
              "--format", "csv")
    csv = tmp_path / "frame_000016.csv"
    xyz = np.loadtxt(csv, delimiter=",", skiprows=1, usecols=(0, 1, 2))
    ints = np.loadtxt(csv, delimiter=",", skiprows=1, usecols=(3, 4, 5, 6, 7), dtype=np.int64)
    f = frames[16]
    assert xyz.shape == (13860, 3)
    for column, name in enumerate(("x", "y", "z")):  # the CSV has 4 decimals
        np.testing.assert_allclose(f[name], xyz[:, column], rtol=0, atol=5.1e-5)
    for column, name in enumerate(("intensity", "ring", "azimuth_cdeg", "t_ns", "return")):
        np.testing.assert_array_equal(f[name].astype(np.int64), ints[:, column], err_msg=name)


def test_info_is_what_the_cli_prints(shared, ishot_cli):
    summary = ishot.info(str(shared(CAPTURE)))
    assert summary == json.loads(ishot_cli("info", "--json", shared(CAPTURE)).stdout)
    assert summary["packets"]["lidar"] == 1902
    assert summary["sensor_model"] == "vlp16"
    assert summary["frames"] == 52


def test_bad_captures_raise_input_error_with_the_reason(shared, tmp_path):
    with pytest.raises(ishot.InputError, match="does not exist"):
        ishot.decode(tmp_path / "none.pcap")
    with pytest.raises(ishot.InputError, match="unknown sensor model 'vlp17'"):
        ishot.decode(shared(CAPTURE), model="vlp17")
    with pytest.raises(ishot.InputError, match="calibration: .* does not exist"):
        ishot.info(str(shared(CAPTURE)), calibration=str(tmp_path / "none.xml"))
    text = tmp_path / "notes.pcap"
    text.write_text("not a capture\n" * 10)
    with pytest.raises(ishot.InputError, match="as a pcap or pcapng capture"):
        ishot.decode(text)


def test_a_truncated_capture_decodes_what_it_holds(shared, tmp_path):
    whole = shared(CAPTURE).read_bytes()
    cut = tmp_path / "cut.pcap"
    cut.write_bytes(whole[: len(whole) // 3 + 7])  # ends inside a record
    frames = ishot.decode(cut)
    assert 10 < len(frames) < 52
    assert ishot.info(str(cut))["file_truncated"] is True
