"""Chapter-3 teacher options of issue 18: the authors' zero initial guess, the number of obstacle points, the
stage-cost scaling, and the counted stall-trap detour reach the teacher's OCP and its stats."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from chapters.ch3_mpc_guidance.config import TeacherSettings, load_config
from chapters.ch3_mpc_guidance.teacher import MPCTeacher, obstacle_points
from chapters.ch3_mpc_guidance.teacher_check import VARIANTS
from chapters.common.config import deep_merge
from envs_src.nav2d import register_nav2d_envs

register_nav2d_envs()


def test_every_teacher_check_variant_is_a_valid_teacher() -> None:
    base = load_config().teacher.model_dump()
    for name, over in VARIANTS.items():
        settings = TeacherSettings.model_validate(deep_merge(base, over))
        cfg = settings.mpc_config()
        assert cfg.n_obstacles == settings.points(), name
    assert load_config().teacher.mpc_config().initial_guess == "warm"  # default unchanged
    assert load_config().teacher.mpc_config().stage_cost_scaling == "none"


def test_authors_zero_teacher_starts_from_zero_and_counts_detours() -> None:
    env = gym.make("Nav2DStatic-v0").unwrapped
    env.reset(seed=0)
    teacher = MPCTeacher({"n_points": 1, "mpc": {"jit": False, "initial_guess": "authors_zero"}})
    assert teacher.solver.config.initial_guess == "authors_zero" and teacher.solver.config.n_obstacles == 1
    assert obstacle_points(env, "scan_sectors", 1).shape[0] <= 1
    for _ in range(5):
        env.step(teacher.act(env))
    assert teacher.last is not None and teacher.last.guess in ("zero", "detour")
    stats = teacher.stats()
    assert stats["solves"] == 5 and stats["detours"] == teacher.solver.guess_counts["detour"]
    assert teacher.solver.guess_counts["warm"] == 0 and teacher.solver.guess_counts["cold"] == 0
    assert np.isfinite(stats["solve_ms"])
