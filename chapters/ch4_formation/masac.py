"""Multi-agent SAC with a shared actor and centralised critics (thesis Sec. 4.4.1-4.4.2, 4.5).

critic="attention" is the thesis's method (ATT / Ours, MAAC critic); critic="mlp" is the MASAC [103]
baseline. CTDE: the actor sees one robot's observation, the critics the joint observation and action.
Each agent i regresses Q_i on y_i = c r_i + gamma (1 - d_i)(min_k Q'_k,i(o', a') - alpha log pi(a'_i | o'_i)),
a' ~ pi for every agent; the actor minimises alpha log pi(a_i | o_i) - min_k Q_k,i(o, a) summed over i,
with the gradient of Q_i flowing through a_i only.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from collections.abc import Iterable
from pathlib import Path
from typing import Any, ClassVar, Literal, Self

import numpy as np
import torch
from torch import nn

from chapters.ch4_formation.networks import (
    ACTION_DIM,
    SCAN_DIM,
    STATE_DIM,
    AttentionCritic,
    MLPCritic,
    ScanActor,
    soft_update,
)
from chapters.ch4_formation.replay import JointBatch, JointReplayBuffer
from chapters.common.config import StrictModel
from chapters.common.minimisers import OptimizerMinimiser


class AgentConfig(StrictModel):
    """Hyperparameters shared by MASAC and MADDPG (thesis Sec. 4.5; reference sheet "Training")."""

    gamma: float = 0.99  # sheet (SAC_ATT.py)
    reward_scale: float = 2.0  # sheet: the code multiplies rewards by 2
    lr: float = 3e-4  # thesis Sec. 4.5: all modules
    batch_size: int = 128  # thesis Sec. 4.5 (the code uses 256; the sheet says follow 128)
    buffer_size: int = 1_000_000  # thesis Sec. 4.5
    learning_starts: int = 2000  # sheet: REPLAY_INITIAL
    tau: float = 1e-3  # sheet
    actor_grad_clip: float = 0.2  # sheet: clip_grad_norm on the actor
    critic_grad_clip: float = 1.0  # sheet: clip_grad_norm on the critic
    hidden: int = 256  # thesis Sec. 4.5: (256, 256) MLPs for actor and critic
    scan_features: int = 10  # sheet: scan encoder -> 10 features
    scan_hidden: int = 256  # sheet "FC256 -> 10" read as Linear(1088, 256)-ReLU-Linear(256, 10); 0: direct
    actor_activation: Literal["relu", "gelu"] = "relu"  # thesis ReLU (the code's GELU as option)
    mlp_critic_inputs: Literal["state", "obs"] = "state"  # sheet: critic state = all actor states


class MASACConfig(AgentConfig):
    """MASAC / ATT hyperparameters."""

    alpha0: float = 0.1  # sheet: initial entropy coefficient
    learn_alpha: bool = True  # thesis Sec. 4.5: optimised online
    target_entropy: float = -2.0  # -|A| per agent (SAC default for the 2-d action)
    attention_hidden: int = 128  # thesis/sheet: hidden 128
    attention_heads: int = 4  # thesis/sheet: 4 heads (head dim 32)
    # authors' critic (shared_modules): one encoder and one twin-Q pair for all agents, per-agent queries;
    # "per_agent": MAAC's per-agent encoders and heads (this package's old layout)
    critic_sharing: Literal["shared", "per_agent"] = "shared"
    # MAAC: the other agents' actions in the actor loss are current-policy samples; "buffer" as in MADDPG
    other_actions: Literal["policy", "buffer"] = "policy"


def adam(params: Iterable[nn.Parameter], lr: float, fused: bool = True) -> torch.optim.Adam:
    """Adam with the fused kernel: one op per step instead of several per tensor (~7 % of an update;
    exact, issue 17); fused=False: torch's default implementation."""
    return torch.optim.Adam(params, lr=lr, fused=True if fused else None)


class CTDEAgent(ABC):
    """Plumbing shared by MASAC and MADDPG: seeding, acting, storing, replay and checkpoint I/O.

    exact_speedups (default True; not saved, a loaded agent uses the default): the exact CPU savings of
    `chapters.common.exact_speedups` (fused Adam, the critic frozen in the actor loss, one lerp for the
    targets); False runs the plain code. Results agree to float rounding.
    """

    config_cls: ClassVar[type[AgentConfig]] = AgentConfig
    _modules: ClassVar[tuple[str, ...]] = ()
    _optimizers: ClassVar[tuple[str, ...]] = ()
    #: the update functions' names of the optimisers in `_optimizers` (`chapters.common.minimisers`)
    _minimiser_names: ClassVar[dict[str, str]] = {
        "actor_opt": "actor", "critic_opt": "critic", "alpha_opt": "ent"
    }  # fmt: skip

    def __init__(
        self,
        n_agents: int = 3,
        state_dim: int = STATE_DIM,
        scan_dim: int = SCAN_DIM,
        action_low: tuple[float, float] = (0.0, -0.75),
        action_high: tuple[float, float] = (1.0, 0.75),
        seed: int = 0,
        device: str | torch.device = "cpu",
        config: AgentConfig | None = None,
        exact_speedups: bool = True,
        **hyper: Any,
    ) -> None:
        self.exact_speedups = bool(exact_speedups)
        base = config.model_dump() if config is not None else {}
        self.config = self.config_cls(**{**base, **hyper})  # keyword hyperparameters override `config`
        self.n_agents, self.state_dim, self.scan_dim = n_agents, state_dim, scan_dim
        self.obs_dim = state_dim + scan_dim
        self.action_low, self.action_high = tuple(action_low), tuple(action_high)
        self.seed = seed
        self.device = torch.device(device)
        self.n_updates = 0
        self.rng = np.random.default_rng(seed)  # replay sampling
        self.generator = torch.Generator(device=self.device)  # policy and exploration noise
        self.generator.manual_seed(seed)
        with torch.random.fork_rng(devices=[]):  # initial weights from `seed`, global RNG untouched
            torch.manual_seed(seed)
            self._build()
        self.buffer = JointReplayBuffer(self.config.buffer_size, n_agents, self.obs_dim, ACTION_DIM)

    @abstractmethod
    def _build(self) -> None:
        """Create the actor, critics, targets and optimisers (MASAC and MADDPG differ here)."""

    def _make_actor(self, stochastic: bool) -> ScanActor:
        c = self.config
        return ScanActor(
            self.action_low, self.action_high, self.state_dim, self.scan_dim, c.scan_features, c.scan_hidden,
            c.hidden, c.actor_activation, stochastic,
        ).to(self.device)  # fmt: skip

    def _make_mlp_critic(self, n_q: int) -> MLPCritic:
        c = self.config
        return MLPCritic(
            self.n_agents, self.state_dim, self.scan_dim, ACTION_DIM, c.hidden, n_q, c.mlp_critic_inputs
        ).to(self.device)

    def _obs_tensor(self, obs: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.asarray(obs, dtype=np.float32), device=self.device).reshape(
            -1, self.obs_dim
        )

    def store(
        self,
        obs: np.ndarray,
        action: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        dones: np.ndarray,
    ) -> None:
        """Add one joint transition (the RL action, Sec. 4.6.1; dones = termination, not truncation)."""
        self.buffer.add(obs, action, rewards, next_obs, dones)

    def _batch(self) -> JointBatch | None:
        """A replay mini-batch, or None before `learning_starts` (and before one batch is stored)."""
        if len(self.buffer) < max(self.config.learning_starts, 1):
            return None
        return self.buffer.sample(self.config.batch_size, self.rng, self.device)

    def _minimiser(self) -> OptimizerMinimiser:
        """The optimisers by name, the actor's and critic's gradients clipped (`*_grad_clip`), the
        critic frozen inside the actor's loss with the exact savings."""
        c = self.config
        optimizers = {self._minimiser_names[name]: getattr(self, name) for name in self._optimizers}
        clip = {"critic": c.critic_grad_clip, "actor": c.actor_grad_clip}
        return OptimizerMinimiser(optimizers, self.exact_speedups, clip)

    def reset_replay(self, buffer_size: int | None = None, learning_starts: int | None = None) -> None:
        """A fresh empty buffer (Sec. 4.6.2: stage 2 starts from the stage-1 policy with a new buffer)."""
        if buffer_size is not None:
            self.config.buffer_size = buffer_size
        if learning_starts is not None:
            self.config.learning_starts = learning_starts
        self.buffer = JointReplayBuffer(self.config.buffer_size, self.n_agents, self.obs_dim, ACTION_DIM)

    def save_replay(self, path: str | Path) -> None:
        """Write the replay buffer (filled part only) to one .npz file."""
        self.buffer.save(path)

    def load_replay(self, path: str | Path) -> None:
        """Read a replay buffer written by `save_replay`."""
        self.buffer.load(path)

    def _init_kwargs(self) -> dict[str, Any]:
        """Constructor arguments other than the hyperparameters and the device (kept in checkpoints)."""
        return {
            "n_agents": self.n_agents,
            "state_dim": self.state_dim,
            "scan_dim": self.scan_dim,
            "action_low": list(self.action_low),
            "action_high": list(self.action_high),
            "seed": self.seed,
        }

    def save(self, path: str | Path) -> None:
        """One torch file: constructor arguments, hyperparameters, weights, optimisers, RNG states."""
        state = {
            "class": type(self).__name__,
            "init": self._init_kwargs(),
            "config": self.config.model_dump(),
            "modules": {name: getattr(self, name).state_dict() for name in self._modules},
            "optimizers": {name: getattr(self, name).state_dict() for name in self._optimizers},
            "n_updates": self.n_updates,
            "torch_rng": self.generator.get_state(),
            "numpy_rng": self.rng.bit_generator.state,
        }
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        torch.save(state, Path(path))

    @classmethod
    def _migrate_config(cls, config: dict[str, Any]) -> dict[str, Any]:
        """Hyperparameters of a checkpoint written by an older version, in today's names."""
        return config

    @classmethod
    def load(cls, path: str | Path, device: str | torch.device = "cpu") -> Self:
        """Rebuild an agent saved by `save()` on `device` (the replay buffer comes via `load_replay`)."""
        state = torch.load(Path(path), map_location=device, weights_only=True)
        if state["class"] != cls.__name__:
            raise ValueError(f"{path} holds a {state['class']}, not a {cls.__name__}")
        init = dict(state["init"])
        init["action_low"], init["action_high"] = tuple(init["action_low"]), tuple(init["action_high"])
        agent = cls(**init, device=device, **cls._migrate_config(dict(state["config"])))
        for name, sd in state["modules"].items():
            getattr(agent, name).load_state_dict(sd)
        for name, sd in state["optimizers"].items():
            getattr(agent, name).load_state_dict(sd)
        agent.n_updates = state["n_updates"]
        agent.generator.set_state(state["torch_rng"].cpu())
        agent.rng.bit_generator.state = state["numpy_rng"]
        return agent


class MASAC(CTDEAgent):
    """Multi-agent SAC (CTDE), one shared stochastic actor, twin centralised critics, learned alpha.

    BatchNorm (attention critic): the online critic runs in train mode only for the TD loss (batch
    statistics, running statistics updated once per step from replay data); the target critic is
    always in eval mode with running statistics copied from the online critic; the actor loss uses
    the online critic in eval mode, because batch statistics would normalise away a shift common to
    all policy actions in the batch and so cancel part of the policy gradient.
    """

    config_cls: ClassVar[type[AgentConfig]] = MASACConfig
    _modules = ("actor", "critic", "critic_target", "log_alpha_holder")
    _optimizers = ("actor_opt", "critic_opt", "alpha_opt")
    config: MASACConfig

    def __init__(self, *args: Any, critic: Literal["attention", "mlp"] = "attention", **kwargs: Any) -> None:
        if critic not in ("attention", "mlp"):
            raise ValueError(f"unknown critic '{critic}' (valid: attention, mlp)")
        self.critic_kind = critic
        super().__init__(*args, **kwargs)

    def _build(self) -> None:
        c = self.config
        self.actor = self._make_actor(stochastic=True)
        if self.critic_kind == "attention":
            self.critic: nn.Module = AttentionCritic(
                self.n_agents, self.state_dim, self.scan_dim, ACTION_DIM, c.scan_features, c.scan_hidden,
                c.attention_hidden, c.attention_heads, c.hidden, 2, c.critic_sharing,
            ).to(self.device)  # fmt: skip
        else:
            self.critic = self._make_mlp_critic(n_q=2)
        self.critic_target = copy.deepcopy(self.critic).eval()
        self.critic_target.requires_grad_(False)
        self.log_alpha_holder = nn.ParameterDict(
            {"log_alpha": nn.Parameter(torch.tensor(math.log(c.alpha0), device=self.device))}
        )
        self.actor_opt = adam(self.actor.parameters(), c.lr, self.exact_speedups)
        self.critic_opt = adam(self.critic.parameters(), c.lr, self.exact_speedups)
        self.alpha_opt = adam(self.log_alpha_holder.parameters(), c.lr, self.exact_speedups)

    @property
    def log_alpha(self) -> torch.Tensor:
        return self.log_alpha_holder["log_alpha"]

    @property
    def alpha(self) -> float:
        return float(self.log_alpha.detach().exp())

    @torch.no_grad()
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """obs (N, 52) for any N -> actions (N, 2) within the bounds (sampled unless deterministic)."""
        x = self._obs_tensor(obs)
        a = self.actor.deterministic(x) if deterministic else self.actor.sample(x, self.generator)[0]
        return a.cpu().numpy().astype(np.float32)

    def _init_kwargs(self) -> dict[str, Any]:
        return {**super()._init_kwargs(), "critic": self.critic_kind}

    @classmethod
    def _migrate_config(cls, config: dict[str, Any]) -> dict[str, Any]:
        """Checkpoints from before `critic_sharing` held `shared_encoder` (False: per-agent encoders and
        heads, i.e. today's "per_agent"; True: a shared encoder with per-agent heads, no longer built)."""
        if "shared_encoder" in config and "critic_sharing" not in config:
            if config.pop("shared_encoder"):
                raise ValueError("checkpoint uses the removed shared_encoder=True critic layout")
            config["critic_sharing"] = "per_agent"
        return config

    def update(self) -> dict[str, float]:
        """One step on critic, actor and alpha, then the Polyak target update ({} before learning_starts)."""
        batch = self._batch()
        if batch is None:
            return {}
        c = self.config
        n = batch.rew.shape[1]
        alpha = self.log_alpha.detach().exp()

        with torch.no_grad():
            next_a, next_logp = self.actor.sample(batch.next_obs, self.generator)  # (B, N, 2), (B, N)
            q1_t, q2_t = self.critic_target(batch.next_obs, next_a)
            soft_v = torch.min(q1_t, q2_t) - alpha * next_logp
            y = c.reward_scale * batch.rew + c.gamma * (1.0 - batch.done) * soft_v
        opt = self._minimiser()
        self.critic.train()
        q1, q2 = self.critic(batch.obs, batch.act)
        # 0.5 sum over twins of the MSE (SB3's SAC), summed over agents (each agent's own critic, MAAC)
        critic_loss = 0.5 * ((q1 - y).pow(2) + (q2 - y).pow(2)).mean(0).sum()
        opt.minimise("critic", critic_loss)

        self.critic.eval()
        with opt.frozen(self.critic):  # no weight gradients for the critic here (exact savings)
            a, logp = self.actor.sample(batch.obs, self.generator)
            others = batch.act if c.other_actions == "buffer" else None
            q_pi = torch.min(*self.critic(batch.obs, a, others=others, own_action_grad=True))
            actor_loss = (alpha * logp - q_pi).mean(0).sum()
            opt.minimise("actor", actor_loss)

        if c.learn_alpha:
            opt.minimise("ent", -(self.log_alpha * (logp.detach() + c.target_entropy)).mean())

        soft_update(self.critic_target, self.critic, c.tau, self.exact_speedups)
        self.n_updates += 1
        return {
            "critic_loss": float(critic_loss.detach()) / n,
            "actor_loss": float(actor_loss.detach()) / n,
            "alpha": self.alpha,
            "entropy": float(-logp.detach().mean()),
            "q_mean": float(q1.detach().mean()),
        }
