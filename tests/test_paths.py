"""roadside.paths: one profile's results never overwrite another's."""

import roadside.paths as paths


def test_only_the_main_profile_writes_to_the_top_of_results(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "ROOT", tmp_path)
    monkeypatch.setattr(paths, "RESULTS_DIR", tmp_path / "results")
    main = paths.results_paths("results", paths.MAIN_PROFILE)
    smoke = paths.results_paths("results", "smoke")
    assert main.metrics == tmp_path / "results" / "metrics"
    assert smoke.metrics == tmp_path / "results" / "smoke" / "metrics" and smoke.metrics.is_dir()
    assert paths.results_paths(tmp_path / "results", "paper").root == tmp_path / "results" / "paper"  # absolute too
    assert paths.results_paths(tmp_path / "mine", "smoke").root == tmp_path / "mine"  # elsewhere: as asked
    monkeypatch.setattr(paths, "BUILD_DIR", tmp_path / "build")
    assert paths.results_paths(None, "smoke").root == tmp_path / "build" / "results-smoke"
