"""postgrasp.distributed on a local Ray with 2 CPUs: the reports equal the serial
ones exactly and in order, and a worker killed mid-run is retried without losing or
duplicating a scene."""
import os
import pathlib

import pytest

import postgrasp as pg
from postgrasp.distributed import sweep_many

ray = pytest.importorskip("ray") if os.environ.get("POSTGRASP_REQUIRE_RAY") != "1" else __import__("ray")

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENES = [ROOT / "assets" / "scenes" / s for s in ["planar_fig3.toml", "peg_push.toml", "peg_rotate.toml", "pick_place.toml"]]


@pytest.fixture(scope="module")
def local_ray():
    # the test's hook travels to the workers by value (they cannot import this file)
    import sys

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


def test_reports_equal_the_serial_ones_in_order(local_ray):
    serial = [pg.sweep(s, no_timing=True) for s in SCENES]
    got = sweep_many(SCENES, no_timing=True)
    assert got == serial
    assert got[::-1] != serial  # the order matters: the rejecting case


class _KillOnce:
    """Kills its worker the first time it sees `victim` (a marker file says so)."""

    def __init__(self, victim, marker):
        self.victim, self.marker = str(victim), str(marker)

    def __call__(self, scene):
        if scene == self.victim and not os.path.exists(self.marker):
            open(self.marker, "w").close()
            os._exit(1)  # the worker process dies mid-task


def test_a_killed_worker_is_retried(local_ray, tmp_path):
    marker = tmp_path / "killed"
    before = _KillOnce(SCENES[1], marker)
    got = sweep_many(SCENES, no_timing=True, before=before)
    assert marker.exists(), "the worker was killed"
    assert got == [pg.sweep(s, no_timing=True) for s in SCENES]


def test_a_bad_scene_raises_its_error(local_ray, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nurdf = 3\n")
    with pytest.raises(Exception, match="bad.toml"):
        sweep_many([SCENES[0], bad])


CHUNKED = [ROOT / "assets" / "scenes" / s for s in ["pick_place.toml", "shelf_mesh.toml", "peg_rotate.toml"]]


def test_grasp_chunks_of_a_scene_merge_into_its_sweep(local_ray):
    # 6, 6 and 8 grasps in tasks of 4, 2 and 3: the merged reports equal one sweep each,
    # shelf_mesh's sampling warning included
    serial = [pg.sweep(s, no_timing=True) for s in CHUNKED]
    assert any("can fall between samples" in w for w in serial[1]["warnings"])
    for chunk in (4, 2, 3):
        got = sweep_many(CHUNKED, no_timing=True, chunk=chunk)
        assert got == serial, f"chunk {chunk}"


def test_a_chunk_is_numbered_as_in_the_whole_scene():
    whole = pg.sweep(CHUNKED[0], no_timing=True)
    part = pg.sweep(CHUNKED[0], no_timing=True, grasps=(2, 5))
    assert [g["index"] for g in part["grasps"]] == [3, 4, 5]
    assert part["grasps"] == whole["grasps"][2:5]
    with pytest.raises(ValueError, match="the scene has 6"):
        pg.sweep(CHUNKED[0], grasps=(4, 9))


def test_merge_rejects_a_lost_chunk_and_differently_sampled_chunks():
    from postgrasp.distributed import merge_chunks

    s = CHUNKED[0]
    parts = [pg.sweep(s, no_timing=True, grasps=(a, a + 2)) for a in (0, 2, 4)]
    whole = pg.sweep(s, no_timing=True)
    assert merge_chunks(parts) == whole
    assert merge_chunks(parts[:2]) != whole  # a chunk lost: not the scene's report
    resampled = dict(parts[1], samples=parts[1]["samples"] * 2)
    assert merge_chunks([parts[0], resampled, parts[2]]) is None


def test_a_killed_chunk_is_retried(local_ray, tmp_path):
    marker = tmp_path / "killed-chunk"
    before = _KillOnce(CHUNKED[0], marker)
    got = sweep_many(CHUNKED[:1], no_timing=True, chunk=2, before=before)
    assert marker.exists()
    assert got == [pg.sweep(CHUNKED[0], no_timing=True)]
