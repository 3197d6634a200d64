"""ishot.build_map, ishot.PlaceDb and ishot.Localizer on real KITTI 00 scans (HDL-64,
reflectance): a map of frames 0, 94 and 198 built in Python is the map `ishot build-map
--clouds` builds, and the query 95 localizes to the same pose bits as `ishot localize`, near
its ground truth."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import ishot

KITTI = "real-scans/kitti00-start"
MAP_FRAMES = (0, 94, 198)
QUERY = 95


def read_scan(root, frame):
    return np.fromfile(root / "velodyne" / f"{frame:06d}.bin", dtype=np.float32).reshape(-1, 4)


def lidar_poses(root):
    """T_world_velo per frame: KITTI's cam0 pose times Tr (calib.txt)."""
    tr = next(line for line in (root / "calib.txt").read_text().splitlines()
              if line.startswith("Tr:"))
    Tr = np.vstack([np.array(tr.split()[1:], dtype=float).reshape(3, 4), [0, 0, 0, 1]])
    ids = [int(x) for x in (root / "frame_ids.txt").read_text().split()]
    poses = [np.vstack([np.array(line.split(), dtype=float).reshape(3, 4), [0, 0, 0, 1]])
             for line in (root / "poses.txt").read_text().splitlines() if line.strip()]
    return {i: P @ Tr for i, P in zip(ids, poses)}


@pytest.fixture(scope="module")
def kitti(shared):
    return shared(KITTI + "/frame_ids.txt").parent


@pytest.fixture(scope="module")
def python_map(kitti, tmp_path_factory):
    poses = lidar_poses(kitti)
    out = tmp_path_factory.mktemp("map") / "kitti.ishotdb"
    report = ishot.build_map([read_scan(kitti, f) for f in MAP_FRAMES],
                             [poses[f] for f in MAP_FRAMES], out, frames=MAP_FRAMES)
    assert report["places"] == 3 and report["clouds"] == 3
    return out, report


def test_build_map_makes_the_clis_map(kitti, python_map, ishot_cli, tmp_path):
    path, report = python_map
    # The CLI gets the very poses the Python map was given (P * Tr, each double written so that it
    # reads back the same), so both maps must agree to the bit.
    poses = lidar_poses(kitti)
    pose_file = tmp_path / "velo_poses.txt"
    pose_file.write_text("".join(" ".join(f"{v:.17g}" for v in poses[f][:3].ravel()) + "\n"
                                 for f in sorted(poses)))
    cli = tmp_path / "cli.ishotdb"
    ishot_cli("build-map", "--clouds", kitti / "velodyne", "--poses", pose_file,
              "--frame-ids", kitti / "frame_ids.txt", "--only", ",".join(map(str, MAP_FRAMES)),
              "--out", cli)
    ours, theirs = ishot.PlaceDb(str(path)), ishot.PlaceDb(str(cli))
    a, b = ours.info(), theirs.info()
    for key in ("places", "keypoints", "voxels", "descriptors"):
        assert a[key] == b[key], key
    assert {k: v for k, v in a["metadata"].items() if k != "source"} == \
           {k: v for k, v in b["metadata"].items() if k != "source"}
    assert report["keypoints"] == a["keypoints"] and report["voxels"] == a["voxels"]
    for part, name in ((ours.places, "pose"), (ours.voxels, "x"), (ours.voxels, "intensity"),
                       (ours.keypoints, "z")):
        other = {"pose": theirs.places, "x": theirs.voxels, "intensity": theirs.voxels,
                 "z": theirs.keypoints}[name]
        np.testing.assert_array_equal(part[name], other[name], err_msg=name)


def test_place_db_arrays_are_read_only_views(python_map):
    db = ishot.PlaceDb(str(python_map[0]))
    places = db.places
    assert len(db) == 3
    np.testing.assert_array_equal(places["id"], MAP_FRAMES)
    assert places["pose"].shape == (3, 3, 4)
    assert int(places["keypoints"][:, 1].sum()) == db.info()["keypoints"] == len(db.keypoints["x"])
    assert len(db.voxels["x"]) == db.info()["voxels"]
    with pytest.raises(ValueError):
        places["id"][0] = 7


def test_localize_gives_the_clis_pose_bits_near_the_truth(kitti, python_map, ishot_cli):
    path = str(python_map[0])
    query = kitti / "velodyne" / f"{QUERY:06d}.bin"
    cli = json.loads(ishot_cli("localize", "--db", path, "--cloud", query, "--json",
                               "--time-budget-ms", "0", "--threads", "2").stdout)
    result = ishot.Localizer(path, time_budget_ms=0, threads=2).localize(read_scan(kitti, QUERY))
    assert result["success"] is True and cli["success"] is True
    assert result["pose"] == cli["pose"]  # the same doubles, bit for bit
    assert result["place_id"] == cli["place_id"] == 94
    assert result["top_places"] == cli["top_places"]
    assert result["top_places"][0]["place_id"] == 94
    assert [p["probability"] for p in result["top_places"]] == \
           sorted((p["probability"] for p in result["top_places"]), reverse=True)
    truth = lidar_poses(kitti)[QUERY]
    T = result["T_map_base"]
    assert T.shape == (4, 4)
    np.testing.assert_allclose(T[:3, 3], result["pose"][:3], rtol=0, atol=0)
    assert np.linalg.norm(T[:3, 3] - truth[:3, 3]) < 0.5


def test_bad_input_raises_with_the_reason(python_map, tmp_path):
    path = str(python_map[0])
    localizer = ishot.Localizer(path, threads=1)
    with pytest.raises(ishot.InputError, match=r"N x 4 array .* got shape \(10, 3\)"):
        localizer.localize(np.zeros((10, 3), dtype=np.float32))
    with pytest.raises(ishot.InputError, match="mount applies to a recording"):
        localizer.localize(np.zeros((10, 4), dtype=np.float32), mount="mount.yaml")
    with pytest.raises(ishot.InputError, match="scan: .* does not exist"):
        localizer.localize(tmp_path / "none.pcap")
    with pytest.raises(TypeError):
        ishot.Localizer(path, max_candidate=3)  # a misspelt option is not ignored
    with pytest.raises(ishot.InputError, match="xi must be"):
        ishot.Localizer(path, xi=1.5)
    # Every knob is checked against the CLI's range, not only some.
    for knob, bad in [("max_slack", -1.0), ("min_constraint", 2.0), ("competitors", 101),
                      ("max_free_space_violation", float("nan")), ("time_budget_ms", -5.0),
                      ("max_candidates", 0)]:
        with pytest.raises(ishot.InputError, match=knob + " must be"):
            ishot.Localizer(path, **{knob: bad})
    with pytest.raises(ishot.InputError, match="does not exist"):
        ishot.Localizer(str(tmp_path / "none.ishotdb"))
    damaged = tmp_path / "damaged.ishotdb"
    shutil.copy(path, damaged)
    data = bytearray(damaged.read_bytes())
    data[len(data) // 2] ^= 0x10
    damaged.write_bytes(bytes(data))
    with pytest.raises(ishot.PlaceDbError, match="checksum mismatch"):
        ishot.PlaceDb(str(damaged))
    with pytest.raises(ishot.InputError, match=r"poses\[0\]: not a rigid transform"):
        ishot.build_map([np.zeros((5, 4), np.float32)], [np.diag([2.0, 1, 1, 1])],
                        tmp_path / "m.ishotdb")
    with pytest.raises(ishot.InputError, match="1 clouds but 2 poses"):
        ishot.build_map([np.zeros((5, 4), np.float32)], [np.eye(4), np.eye(4)],
                        tmp_path / "m.ishotdb")
