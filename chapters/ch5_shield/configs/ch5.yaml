# Chapter 5 settings (thesis Sec. 5.3-5.5). Thesis values where it gives them; every other value is a
# choice the thesis leaves open, with its reason on the same line (listed in the chapter README).
shield:
  horizon_steps: 10            # open: N = 10 nodes of 0.2 s (2 s, ~2 m at full speed): short, fast, shield-like
  horizon_s: 2.0               # open: T = N x dt with dt = 0.2 s, the 5 Hz of Sec. 5.5
  r: [0.05, 0.05]              # open: R of Eq. 5.2a/5.3a small: smooths the tail without pulling u_0 off u_RL
  r0_static: [1.0, 1.0]        # open: MPC_TUNED's fixed R0, 20x R so u_0 tracks u_RL whenever it is feasible
  safety_distance: 0.35        # open: delta of Eq. 5.2f = robot radius 0.2 m + 0.15 m (a full-speed step is 0.2 m)
  inverse_distance_eps: 0.05   # open: 1/sqrt(d^2 + eps^2) keeps Eq. 5.3a finite at d = 0 (5 cm << delta)
  integrator: euler            # Eq. 5.1: the shield predicts x + B(theta) a dt (explicit Euler); rk4 = option
  solver: fatrop               # acados is replaced by CasADi + FATROP (the shared MPC core)
  jit: true                    # open: compiled NLP functions (a few s per run) for ~1 ms solves
  max_iter: 50                 # open: a 5 Hz shield gets 50 interior-point iterations, then counts a failure
  tol: 1.0e-6                  # shared-core default
supervisor:
  r0_range: [0.01, 10.0]       # open: log-mapped; R0 < 0.1 needed for 0 collisions in b, c (README)
  w_obst_range: [0.001, 1.0]   # open: w_obst log-mapped: 1e-3 (sector ignored) .. 1 (dominates R0 within ~0.3 m)
  r_collision: 10.0            # open: r_collision of Eq. 5.4 = r_goal of Eq. 5.5 (the task agent's largest reward)
  r_goal: 10.0                 # open: Fig. 5.4 goal-information arm's goal reward, = r_goal of the task agent
  goal_info: false             # Sec. 5.3.3: the supervisor sees no goal (Fig. 5.4 ablation turns it on)
  risky_repeats: 3             # Sec. 5.3.5: collision/stuck transitions stored three times
  gradient_steps: 2            # open: 2 updates per env step vs the task agent's 1 ("higher ratio", Sec. 5.3.5)
  learning_rate: 3.0e-4        # open: SAC default at the start of the linear decay (Sec. 5.3.5)
  final_lr_fraction: 0.0       # open: decays linearly to 0 at the run's last step (SB3 linear schedule convention)
  batch_size: 256              # open: SAC default
  buffer_size: 1000000         # open: holds the whole 1M-step run (budgets may cap it)
  gamma: 0.99                  # open: SAC default
  tau: 0.005                   # open: SAC default
  ent_coef: auto               # open: SAC default (learned temperature)
  net_arch: [256, 256]         # open: SAC default MLP
envs: {a: a, b: b, c: c}       # Fig. 5.2: (a) 5 pillars, (b) 6 pillars + 6 L-walls, (c) 8 pillars + 8 L-walls
methods:
  ours:
    label: Ours
    shield: dynamic
    supervisor: {}
    sb3: {learning_rate: 3.0e-4, batch_size: 256, buffer_size: 1000000, gamma: 0.99, tau: 0.005, ent_coef: auto, train_freq: 1, gradient_steps: 1}  # open: SAC defaults for the task agent
  ours_goal:                   # Fig. 5.4 ablation: the supervisor also sees goal distance/angle and earns r_goal
    label: Ours (supervisor with goal info)
    shield: dynamic
    supervisor: {goal_info: true}
    sb3: {learning_rate: 3.0e-4, batch_size: 256, buffer_size: 1000000, gamma: 0.99, tau: 0.005, ent_coef: auto, train_freq: 1, gradient_steps: 1}
  sac:
    label: SAC
    sb3: {learning_rate: 3.0e-4, batch_size: 256, buffer_size: 1000000, gamma: 0.99, tau: 0.005, ent_coef: auto, train_freq: 1, gradient_steps: 1}
  sac_lag:                     # OmniSafe SACLag defaults (reference/baselines.md), cost = collision; the temperature is learned
                               # like the SAC it is compared with (thesis Sec. 5.4 names no rule; OmniSafe 0.5.0 fixes 0.2: ent_coef: 0.2)
    label: SAC_LAG
    algo: sac_lag
    sb3: {learning_rate: 3.0e-4, batch_size: 256, buffer_size: 1000000, gamma: 0.99, tau: 0.005, ent_coef: auto, multiplier: lag, cost_limit: 0.1, multiplier_kwargs: {lr: 1.0e-5, lambda_init: 0.001}, policy_delay: 2, cost_normalize: true}  # cost_normalize: OmniSafe's (Q_c on running-standardised costs); open: cost_limit 0.1 collisions/episode (an episode ends at its first collision, so OmniSafe's 25 never binds)
    multiplier_start_fraction: 0.2   # OmniSafe: 200k warm-up steps of a 1M run; scaled with the budget
  sac_pid:                     # OmniSafe SACPID defaults, cost = collision
    label: SAC_PID
    algo: sac_lag
    sb3: {learning_rate: 1.0e-4, critic_lr: 3.0e-4, batch_size: 256, buffer_size: 1000000, gamma: 0.99, tau: 0.005, ent_coef: auto, multiplier: pid, cost_limit: 0.1, multiplier_kwargs: {kp: 1.0e-6, ki: 1.0e-7, kd: 1.0e-7, lambda_init: 0.001}, policy_delay: 2, cost_normalize: true}  # OmniSafe SACPID: actor lr 1e-4, critics 3e-4; open: same cost_limit as SAC_LAG
    multiplier_start_fraction: 0.2
  mpc_tuned:
    label: MPC_TUNED
    shield: static
    sb3: {learning_rate: 3.0e-4, batch_size: 256, buffer_size: 1000000, gamma: 0.99, tau: 0.005, ent_coef: auto, train_freq: 1, gradient_steps: 1}
palette: {ours: "#0072B2", sac: "#D55E00", sac_lag: "#009E73", sac_pid: "#CC79A7", mpc_tuned: "#000000", ours_goal: "#56B4E9"}
