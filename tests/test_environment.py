"""pyproject.toml, environment.yml and requirements.lock name the same pinned packages."""

import re

import tomllib
import yaml

from roadside.paths import ROOT


def _norm(req: str) -> tuple[str, str]:
    name, _, version = req.partition("==")
    return re.sub(r"[-_.]+", "-", name.strip().lower()), version.strip()


def _pyproject() -> dict[str, str]:
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(data["dependencies"]) + [r for group in data["optional-dependencies"].values() for r in group]
    return dict(_norm(r) for r in reqs)


def test_every_dependency_is_pinned():
    for name, version in _pyproject().items():
        assert re.fullmatch(r"\d+(\.\d+)*(\.post\d+)?", version), f"{name} is not pinned exactly"


def test_environment_yml_matches_pyproject():
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    pip_section = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    conda_pins = dict(_norm(r) for r in pip_section if not r.startswith("-e"))
    assert conda_pins == _pyproject()


def test_lock_contains_the_same_versions():
    lines = [ln for ln in (ROOT / "requirements.lock").read_text().splitlines() if ln and not ln.startswith("#")]
    lock = dict(_norm(ln) for ln in lines if "==" in ln)
    for name, version in _pyproject().items():
        assert lock.get(name) == version, f"{name}: pyproject {version}, lock {lock.get(name)}"
