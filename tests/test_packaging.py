"""The package as a user gets it: a non-editable install in a fresh venv (its data files and the workflow
running on it), and the message a missing pybullet (the optional `ch5` extra) gives."""

from __future__ import annotations

import importlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import pytest

REPO = Path(__file__).resolve().parents[1]
HINT = re.escape('pip install "predictive-safety-rl[ch5]"')  # what a missing pybullet says to do
#: the modules that import pybullet, directly or through envs_src.bullet_nav.env
PYBULLET_MODULES = (
    "envs_src.bullet_nav.arena",
    "envs_src.bullet_nav.lidar",
    "envs_src.bullet_nav.env",
    "chapters.ch5_shield.shielded",
    "chapters.ch5_shield.methods",
    "chapters.ch5_shield.train",
    "chapters.ch5_shield.fig5_5",
)
#: top-level folders of a checkout that a build must not see (outputs, environments, caches)
NOT_SOURCE = set(".git .venv venv build dist results figures tables reports shared .snakemake".split())
#: the cheapest target that reads chapter-4 package data (reference/thesis_values.yaml): two 300-step
#: trainings of one method, one test suite, one table
SMOKE_TARGET = "tables/table4_3.md"


@pytest.fixture
def no_pybullet(monkeypatch: pytest.MonkeyPatch) -> None:
    """pybullet unimportable; the modules that need it are imported afresh (and restored afterwards)."""
    monkeypatch.setitem(sys.modules, "pybullet", None)
    for name in PYBULLET_MODULES:
        monkeypatch.delitem(sys.modules, name, raising=False)


def test_bullet_nav_env_without_pybullet_says_how_to_install(no_pybullet: None) -> None:
    with pytest.raises(ImportError, match=HINT):
        gym.make("BulletNavA-v0")
    with pytest.raises(ImportError, match=HINT):
        from envs_src.bullet_nav import BulletNavEnv  # noqa: F401
    with pytest.raises(ImportError, match=HINT):
        importlib.import_module("envs_src.bullet_nav.lidar")


def test_ch5_training_without_pybullet_says_how_to_install(no_pybullet: None) -> None:
    with pytest.raises(ImportError, match=HINT) as err:
        importlib.import_module("chapters.ch5_shield.train")
    assert err.value.name == "pybullet"


def test_envs_src_imports_and_registers_without_pybullet() -> None:
    """In a fresh interpreter, so that nothing imported before counts."""
    code = (
        "import sys; sys.modules['pybullet'] = None\n"
        "import gymnasium, envs_src\n"
        "from envs_src.bullet_nav import BULLET_NAV_IDS, BulletNavConfig, sample_layout\n"
        "assert set(BULLET_NAV_IDS) <= set(gymnasium.registry)\n"
        "import chapters.ch5_shield.config, chapters.ch5_shield.shields, chapters.ch5_shield.claims\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-3000:]


# --- non-editable install ------------------------------------------------------------------------------


def _ignore(top: Path):
    def ignore(folder: str, names: list[str]) -> set[str]:
        skip = {n for n in names if n == "__pycache__" or n.endswith((".egg-info", ".pyc"))}
        if Path(folder) == top:
            skip |= NOT_SOURCE & set(names)
        return skip

    return ignore


def _run(cmd: list[str], *, timeout: float, **kwargs) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kwargs)
    assert proc.returncode == 0, f"{cmd}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """`pip install <repo> -c constraints/cpu.txt` (not editable) into a fresh venv (no system site-packages).

    The build reads a copy of the sources without build outputs: setuptools builds in the source tree and
    would otherwise package whatever an earlier build left in `build/lib` (and write into the checkout).
    `--no-compile` skips byte-compiling torch & co. (~2 min); the jobs cache the bytecode of what they
    import under PYTHONPYCACHEPREFIX instead (PYTHONDONTWRITEBYTECODE would make each recompile it).
    """
    root = tmp_path_factory.mktemp("packaging")
    src, venv, outside = root / "src", root / "venv", root / "outside"
    shutil.copytree(REPO, src, ignore=_ignore(REPO))
    outside.mkdir()
    drop = ("PYTHONPATH", "PYTHONHOME", "PYTHONDONTWRITEBYTECODE", "VIRTUAL_ENV", "PIP_REQUIRE_VIRTUALENV")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPYCACHEPREFIX"] = str(root / "pyc")
    t0 = time.monotonic()
    _run([sys.executable, "-m", "venv", str(venv)], timeout=120, env=env)
    py = str(venv / "bin" / "python")
    # the venv's pip may be old: a current one resolves the ~90 dependencies several times faster
    pip, cpu = [py, "-m", "pip", "install", "-q"], REPO / "constraints" / "cpu.txt"
    _run([*pip, "--upgrade", "pip"], timeout=300, env=env, cwd=outside)
    _run([*pip, "--no-compile", str(src), "-c", str(cpu)], timeout=900, env=env, cwd=outside)
    print(f"fresh venv and non-editable install: {time.monotonic() - t0:.0f} s")
    code = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    purelib = _run([py, "-c", code], timeout=60, env=env, cwd=outside).stdout.strip()
    return {"python": py, "site": Path(purelib), "env": env, "outside": outside, "root": root}


def _origin(installed: dict, module: str, cwd: Path) -> Path:
    code = f"import {module} as m; print(m.__file__)"
    out = _run([installed["python"], "-c", code], timeout=120, env=installed["env"], cwd=cwd).stdout
    return Path(out.strip())


@pytest.mark.slow
def test_install_has_every_data_file_the_chapters_read(installed: dict) -> None:
    site = installed["site"]
    assert _origin(installed, "chapters", installed["outside"]).is_relative_to(site)
    data = [
        p.relative_to(REPO)
        for top in ("chapters", "envs_src")
        for p in sorted((REPO / top).rglob("*"))
        if p.is_file()
        and p.suffix not in (".py", ".pyc")
        and p.name != "README.md"
        and "__pycache__" not in p.parts
    ]
    assert any(p.parts[1] == "ch4_formation" for p in data)
    missing = [str(p) for p in data if not (site / p).is_file()]
    assert not missing, f"not installed (add to pyproject.toml [tool.setuptools.package-data]): {missing}"
    # each chapter's DEFAULT_CONFIG (what its CLIs read without --config) loads from the installed package
    code = (
        "from chapters.ch3_mpc_guidance import config as c3\n"
        "from chapters.ch4_formation import config as c4\n"
        "from chapters.ch5_shield import config as c5\n"
        "from chapters.ch6_regulator import config as c6\n"
        "for c in (c3, c4, c5, c6): c.load_config()\n"
    )
    _run([installed["python"], "-c", code], timeout=300, env=installed["env"], cwd=installed["outside"])


@pytest.mark.slow
def test_installed_package_builds_a_ch4_smoke_table(installed: dict) -> None:
    work = installed["root"] / "work"
    cmd = [installed["python"], "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(work)]
    cmd += ["--config", "budget=smoke", "-c1", SMOKE_TARGET]
    t0 = time.monotonic()
    proc = subprocess.run(
        cmd, capture_output=True, text=True, timeout=900, env=installed["env"], cwd=installed["outside"]
    )
    print(f"snakemake {SMOKE_TARGET}: {time.monotonic() - t0:.0f} s")
    logs = "".join(p.read_text()[-2000:] for p in sorted(work.glob("results/smoke/ch4/logs/*.log")))
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:] + logs
    md = (work / SMOKE_TARGET).read_text()
    assert "Budget `smoke`" in md and "| 90.3 |" in md  # the thesis's static_4 success rate, from the package
    # the jobs ran the installed package: what they import resolves to site-packages, not the checkout ...
    origin = _origin(installed, "chapters.ch4_formation.tables", work)
    assert origin.is_relative_to(installed["site"]) and not origin.is_relative_to(REPO), origin
    # ... and the runs' own records say so: the installed package has no git checkout around it
    for stage in ("stage1", "stage2"):
        prov = json.loads((work / f"results/smoke/ch4/runs/{stage}/ours/seed0/provenance.json").read_text())
        assert prov["git"]["commit"] is None, prov["git"]
