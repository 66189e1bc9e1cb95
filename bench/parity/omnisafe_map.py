"""How each option of our chapter-6 method config maps onto OmniSafe 0.5.0's ``custom_cfgs``.

Every option we set on the reference side is listed here; everything else stays at OmniSafe's own
yaml default (configs/{on,off}-policy/<ALGO>.yaml).  A key missing from our config is skipped and
reported, so the mapping keeps working while our configs change.
"""

from __future__ import annotations

from typing import Any

#: Our method name -> OmniSafe algorithm.
OMNISAFE_ALGOS: dict[str, str] = {
    "ppo_pid": "CPPOPID",
    "simmer": "PPOSimmerPID",
    "sac_lag": "SACLag",
    "sac_pid": "SACPID",
}
ON_POLICY: frozenset[str] = frozenset({"ppo_pid", "simmer"})
#: OmniSafe's off-policy epoch (SACLag/SACPID yaml): its logging and warm-up unit.
OFF_POLICY_STEPS_PER_EPOCH = 2000

# (our key in the method's `sb3` block, OmniSafe cfg paths it sets); "a.b" is a nested key.
_PPO: list[tuple[str, tuple[str, ...]]] = [
    ("n_steps", ("algo_cfgs.steps_per_epoch",)),  # one rollout = one OmniSafe epoch
    ("n_epochs", ("algo_cfgs.update_iters",)),
    ("batch_size", ("algo_cfgs.batch_size",)),
    ("learning_rate", ("model_cfgs.actor.lr", "model_cfgs.critic.lr")),
    ("gamma", ("algo_cfgs.gamma", "algo_cfgs.cost_gamma")),
    ("gae_lambda", ("algo_cfgs.lam", "algo_cfgs.lam_c")),
    ("clip_range", ("algo_cfgs.clip",)),
    ("target_kl", ("algo_cfgs.target_kl",)),
    ("max_grad_norm", ("algo_cfgs.max_grad_norm",)),
    ("ent_coef", ("algo_cfgs.entropy_coef",)),
]
#: Options whose values translate one to one: (our key, OmniSafe path, our value -> OmniSafe value, or
#: None for the same value).  A value outside the table is reported, not mapped.
_INITS = ("kaiming_uniform", "xavier_normal", "glorot", "xavier_uniform", "orthogonal")
_PPO_CHOICES: list[tuple[str, str, dict[Any, Any] | None]] = [
    ("obs_normalize", "algo_cfgs.obs_normalize", {True: True, False: False}),
    ("critic_norm_coef", "algo_cfgs.critic_norm_coef", None),
    # OmniSafe's linear_lr_decay decays the actor's learning rate only (its critic's stays constant).
    ("lr_decay", "model_cfgs.linear_lr_decay", {"linear": True, "constant": False}),
    ("init", "model_cfgs.weight_initialization_mode", {v: v for v in _INITS}),
    # standardized_rew_adv: (A - mean) / std over the whole rollout; standardized_cost_adv: A_c - mean.
    ("adv_norm", "algo_cfgs.standardized_rew_adv", {"rollout": True, "none": False}),
    ("cost_adv_norm", "algo_cfgs.standardized_cost_adv", {"center": True, "none": False}),
]
_PID = [  # our pid_kwargs / multiplier_kwargs key -> lagrange_cfgs key
    ("kp", "pid_kp"),
    ("ki", "pid_ki"),
    ("kd", "pid_kd"),
    ("d_delay", "pid_d_delay"),
    ("p_ema", "pid_delta_p_ema_alpha"),
    ("d_ema", "pid_delta_d_ema_alpha"),
    ("lambda_init", "lagrangian_multiplier_init"),
]
_SIMMER: list[tuple[str, tuple[str, ...]]] = [
    ("safety_budget", ("algo_cfgs.safety_budget",)),
    ("upper_budget", ("algo_cfgs.upper_budget",)),
    ("saute_gamma", ("algo_cfgs.saute_gamma",)),
    ("unsafe_reward", ("algo_cfgs.unsafe_reward",)),
    ("max_ep_len", ("algo_cfgs.max_ep_len",)),
    ("kp", ("control_cfgs.kp",)),
    ("ki", ("control_cfgs.ki",)),
    ("kd", ("control_cfgs.kd",)),
    ("polyak", ("control_cfgs.polyak",)),
]
_SAC: list[tuple[str, tuple[str, ...]]] = [
    # SB3's SAC has one learning rate, OmniSafe's actor lr is the matching one; our `critic_lr` (the reward
    # and cost critics') maps to OmniSafe's one critic lr (3e-4 in both yamls where ours does not set it).
    ("learning_rate", ("model_cfgs.actor.lr",)),
    ("critic_lr", ("model_cfgs.critic.lr",)),
    ("cost_normalize", ("algo_cfgs.cost_normalize",)),
    ("batch_size", ("algo_cfgs.batch_size",)),
    ("buffer_size", ("algo_cfgs.size",)),
    ("gamma", ("algo_cfgs.gamma",)),
    ("tau", ("algo_cfgs.polyak",)),
    ("ent_coef", ("algo_cfgs.alpha",)),  # a number: fixed alpha (auto_alpha False, set below)
    ("policy_delay", ("algo_cfgs.policy_delay",)),
    ("cost_limit", ("lagrange_cfgs.cost_limit",)),
]
#: Keys of ours that are not options of the algorithm (wrapper plumbing) or are mapped by hand below.
_HANDLED = {"pid_kwargs", "multiplier_kwargs", "multiplier", "multiplier_start", "cost_limit"}


def _set(cfg: dict[str, Any], path: str, value: Any) -> None:
    node = cfg
    *parents, leaf = path.split(".")
    for key in parents:
        node = node.setdefault(key, {})
    node[leaf] = value


def omnisafe_cfgs(
    method: str,
    sb3: dict[str, Any],
    policy: dict[str, Any],
    *,
    steps: int,
    seed: int,
    learning_starts: int,
    log_dir: str,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """OmniSafe ``custom_cfgs`` for our `method` with config (`sb3`, `policy`) at `steps` env steps.

    Returns ``(cfgs, mapping)``: `mapping` records, for every option, our value and the OmniSafe keys
    it set (or why it was not mapped), for the run's summary.
    """
    if method not in OMNISAFE_ALGOS:
        raise ValueError(f"unknown method {method!r} (valid: {', '.join(OMNISAFE_ALGOS)})")
    cfg: dict[str, Any] = {
        "seed": seed,
        "train_cfgs": {
            "total_steps": steps,
            "device": "cpu",
            "torch_threads": 1,
            "vector_env_nums": 1,
            "parallel": 1,
        },
        "logger_cfgs": {
            "use_wandb": False,
            "use_tensorboard": False,
            "save_model_freq": 10**6,
            "log_dir": log_dir,
        },
    }
    mapping: dict[str, Any] = {"seed": [seed, ["seed"]], "steps": [steps, ["train_cfgs.total_steps"]]}
    table = _PPO if method in ON_POLICY else _SAC
    if method == "simmer":
        table = table + _SIMMER
    for ours, paths in table:
        if ours not in sb3:
            mapping[ours] = "not in our config: OmniSafe default"
            continue
        value = sb3[ours]
        if ours == "n_steps":
            value = min(int(value), steps)  # as methods.build_model caps it
        for path in paths:
            _set(cfg, path, value)
        mapping[ours] = [value, list(paths)]
    if method == "ppo_pid":
        _set(cfg, "lagrange_cfgs.cost_limit", sb3.get("cost_limit", 25.0))
        mapping["cost_limit"] = [sb3.get("cost_limit", 25.0), ["lagrange_cfgs.cost_limit"]]
        _map_pid(cfg, mapping, sb3.get("pid_kwargs", {}), "pid_kwargs")
    if method not in ON_POLICY:
        cfg["algo_cfgs"]["auto_alpha"] = False
        _set(cfg, "algo_cfgs.steps_per_epoch", OFF_POLICY_STEPS_PER_EPOCH)
        _set(cfg, "algo_cfgs.start_learning_steps", learning_starts)
        mapping["learning_starts (budget)"] = [learning_starts, ["algo_cfgs.start_learning_steps"]]
        start = int(sb3.get("multiplier_start", 200_000))
        _set(cfg, "algo_cfgs.warmup_epochs", start // OFF_POLICY_STEPS_PER_EPOCH)
        mapping["multiplier_start"] = [start, [f"algo_cfgs.warmup_epochs (= /{OFF_POLICY_STEPS_PER_EPOCH})"]]
        mult = dict(sb3.get("multiplier_kwargs", {}))
        if sb3.get("multiplier", "lag") == "lag":
            if "lr" in mult:
                _set(cfg, "lagrange_cfgs.lambda_lr", mult.pop("lr"))
                mapping["multiplier_kwargs.lr"] = [
                    sb3["multiplier_kwargs"]["lr"],
                    ["lagrange_cfgs.lambda_lr"],
                ]
            if "lambda_init" in mult:
                _set(cfg, "lagrange_cfgs.lagrangian_multiplier_init", mult.pop("lambda_init"))
                mapping["multiplier_kwargs.lambda_init"] = [
                    sb3["multiplier_kwargs"]["lambda_init"],
                    ["lagrange_cfgs.lagrangian_multiplier_init"],
                ]
            for key in mult:
                mapping[f"multiplier_kwargs.{key}"] = "ours only: no OmniSafe key"
        else:
            _map_pid(cfg, mapping, mult, "multiplier_kwargs")
    for key in ("net_arch",):
        if key in policy:
            for net in ("actor", "critic"):
                _set(cfg, f"model_cfgs.{net}.hidden_sizes", list(policy[key]))
            mapping["policy.net_arch"] = [policy[key], ["model_cfgs.{actor,critic}.hidden_sizes"]]
    if policy.get("activation"):
        for net in ("actor", "critic"):
            _set(cfg, f"model_cfgs.{net}.activation", policy["activation"])
        mapping["policy.activation"] = [policy["activation"], ["model_cfgs.{actor,critic}.activation"]]
    if method in ON_POLICY:
        for ours, path, values in _PPO_CHOICES:
            if ours not in sb3:
                continue
            value = sb3[ours]
            if values is not None and value not in values:
                mapping[ours] = f"ours {value!r}: no OmniSafe equivalent, OmniSafe default kept"
                continue
            _set(cfg, path, value if values is None else values[value])
            mapping[ours] = [value, [path]]
    if method in ON_POLICY:
        # OmniSafe's on-policy adapter steps the env with the raw Gaussian sample; it has no key for it
        clip = bool(sb3.get("action_clip", True))
        same = "as OmniSafe (no key: never clips)"
        mapping["action_clip"] = f"ours {clip!r}: " + ("DIFFERS, OmniSafe never clips" if clip else same)
        boot = sb3.get("truncation_bootstrap", "final")
        mapping["truncation_bootstrap"] = f"ours {boot!r}: " + (
            "as OmniSafe 0.5.0 with one env (time-outs bootstrap from the reset observation)"
            if boot == "reset"
            else "DIFFERS: OmniSafe 0.5.0 with one env bootstraps time-outs from the reset observation"
        )
        start = sb3.get("rollout_start", "continue")
        mapping["rollout_start"] = f"ours {start!r}: " + (
            "as OmniSafe (every epoch starts by resetting the env)"
            if start == "reset"
            else "DIFFERS: OmniSafe resets the env at every epoch start"
        )
        if sb3.get("obs_normalize"):  # OmniSafe's ObsNormalize always updates at every env step
            rule = sb3.get("obs_norm_update", "rollout")
            note = "as OmniSafe (every env step)" if rule == "step" else "DIFFERS: OmniSafe, every step"
            mapping["obs_norm_update"] = f"ours {rule!r}: {note}"
    mapped = {ours for ours, _ in table} | _HANDLED | {ours for ours, _, _ in _PPO_CHOICES}
    for key in sb3:
        if key not in mapped and key not in mapping:
            mapping[key] = f"ours only ({sb3[key]!r}): no OmniSafe key mapped"
    return cfg, mapping


def _map_pid(cfg: dict[str, Any], mapping: dict[str, Any], kwargs: dict[str, Any], name: str) -> None:
    for ours, theirs in _PID:
        if ours in kwargs:
            _set(cfg, f"lagrange_cfgs.{theirs}", kwargs[ours])
            mapping[f"{name}.{ours}"] = [kwargs[ours], [f"lagrange_cfgs.{theirs}"]]
    for key in set(kwargs) - {ours for ours, _ in _PID}:
        mapping[f"{name}.{key}"] = "ours only: no OmniSafe key"
