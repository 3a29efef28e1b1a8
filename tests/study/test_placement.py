"""The sweep: a two-task run on a local Ray, its table, resuming on the process pool, refused folders."""

from dataclasses import replace

import pytest

from roadside.config import ConfigError, load_profile
from roadside.study.placement import (
    StudyError,
    pooled,
    read_table,
    run_placement_study,
)

# the module's Ray cluster on the xdist worker of the other Ray test (make test runs pytest with --dist loadgroup):
# two local clusters started side by side would compete for the two cores, where Ray's start already needs
# retries under load (roadside.dataset.raypool)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("ray")]


@pytest.fixture(scope="module")
def profile():
    p = load_profile("smoke")
    grid = replace(p.study.placement, heights_m=(3.17, 10.0), pitches_deg=(10.0,), frames=2, shards=1)
    return replace(p, study=replace(p.study, placement=grid))


@pytest.fixture(scope="module")
def sweep(profile, tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "placement"
    path = run_placement_study(profile, out, executor="ray", workers=1, show_progress=False)
    return out, path


def test_two_tasks_on_a_local_ray(sweep):
    out, path = sweep
    table = read_table(path)
    assert table.num_rows == 2 * 1 * 5  # placements x shards x (3 bands, all, queued)
    rows = table.to_pylist()
    assert {r["placement"] for r in rows} == {"h3.17_p10_640x480_c64", "h10_p10_640x480_c64"}
    assert [r["band"] for r in rows[:5]] == ["0-30m", "30-50m", "50-100m", "all", "queued"]
    for r in rows:
        assert r["seen_both"] <= min(r["seen_lidar"], r["seen_camera"]) <= max(r["seen_lidar"], r["seen_camera"])
        assert r["seen_either"] == r["seen_lidar"] + r["seen_camera"] - r["seen_both"] <= r["vehicles"]
        assert r["seen_camera"] <= min(r["seen_box"], r["seen_visible"]) and r["task_s"] > 0
    by_band = {(r["placement"], r["band"]): r for r in rows}
    for p in ("h3.17_p10_640x480_c64", "h10_p10_640x480_c64"):
        assert by_band[p, "all"]["vehicles"] == sum(by_band[p, b]["vehicles"] for b in ("0-30m", "30-50m", "50-100m"))
        assert by_band[p, "all"]["vehicles"] > 0
    assert (out / "traffic" / "shard_000.npz").is_file() and (out / "study.json").is_file()


def test_resume_skips_finished_tasks_and_recomputes_the_same_numbers(sweep, profile):
    out, path = sweep
    placements = sorted({r["placement"] for r in read_table(path).to_pylist()})
    kept = out / "tasks" / placements[0] / "shard_000.parquet"
    redo = out / "tasks" / placements[1] / "shard_000.parquet"
    before = read_table(redo).to_pylist()
    kept_mtime = kept.stat().st_mtime_ns
    redo.unlink()
    run_placement_study(profile, out, executor="pool", workers=1, show_progress=False)
    assert kept.stat().st_mtime_ns == kept_mtime
    after = read_table(redo).to_pylist()
    timing = ("task_s", "setup_s")
    assert [{k: v for k, v in r.items() if k not in timing} for r in after] == \
        [{k: v for k, v in r.items() if k not in timing} for r in before]
    shares = {r["placement"]: r for r in pooled(read_table(path)) if r["band"] == "all"}
    assert set(shares) == set(placements)


def test_a_folder_holds_one_study(sweep, profile):
    out, _ = sweep
    other = replace(profile, study=replace(profile.study, placement=replace(profile.study.placement, seed=5)))
    with pytest.raises(StudyError, match="holds another placement study"):
        run_placement_study(other, out, executor="pool", workers=1, show_progress=False)


def test_bad_arguments_fail_before_work(tmp_path, profile):
    with pytest.raises(StudyError, match="--executor"):
        run_placement_study(profile, tmp_path / "a", executor="dask")
    with pytest.raises(StudyError, match="--address"):
        run_placement_study(profile, tmp_path / "a", executor="pool", address="auto")
    with pytest.raises(StudyError, match="--workers"):
        run_placement_study(profile, tmp_path / "a", workers=0)
    grid = replace(profile.study.placement, lidar_channels=(128,), lidar_points_scale_with_channels=False)
    bad = replace(profile, rig=replace(profile.rig, lidar=replace(profile.rig.lidar, points_per_second=1300)),
                  study=replace(profile.study, placement=grid))  # 128 beams at 20 Hz need 2,560 points/s
    with pytest.raises(ConfigError, match="study.placement: placement h3.17_p10_640x480_c128: rig.points_per_second"):
        run_placement_study(bad, tmp_path / "b", executor="pool")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
