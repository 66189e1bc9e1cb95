# Chapter 4 settings (thesis Sec. 4.4-4.6). Thesis values where it gives them, the authors' code
# (../shared/reference/ch3_ch4_authors_code.md) where it is silent; every other value is a choice the
# thesis leaves open, with its reason on the same line (listed in the chapter README).
env:                              # keywords of envs_src.formation.FormationEnv (its config lists them all)
  n_robots: 3                     # Sec. 4.6: three robots in training
  terminal_penalty: per_robot     # code, Sec. 4.4.1: -7000 + done for the robot whose rule fired (team: all)
filter: {}                        # FilterConfig defaults (safety_filter.py): Eq. 4.2, code R0, R; D = 40
dmpc: {}                          # DMPCConfig defaults (dmpc.py)
mpc_deviation_weight: 5.0         # code: r4, r5 = -5 |v_RL - v_MPC|, -5 |w_RL - w_MPC| (Sec. 4.4.3 penalty)
agents:                           # hyperparameters on top of MASACConfig / MADDPGConfig defaults (Sec. 4.5)
  masac: {critic_sharing: shared} # code: one encoder + twin-Q pair for all agents (per_agent: old)
  maddpg: {}
stages:                           # Sec. 4.6.2: two stages; stage 2 adds obstacles and starts from stage 1
  stage1: {scenario: empty}
  stage2: {scenario: cylinders, init_from: stage1}
methods:
  ours:       {label: Ours (ATT_MPC), algo: masac, critic: attention, train_filter: true,  test_filter: true}
  att:        {label: ATT,            algo: masac, critic: attention, train_filter: false, test_filter: false}
  masac:      {label: MASAC,          algo: masac, critic: mlp,       train_filter: false, test_filter: false}
  maddpg:     {label: MADDPG,         algo: maddpg,                   train_filter: false, test_filter: false}
  dmpc:       {label: DMPC,           algo: dmpc}
  ours_nompc: {label: Ours without MPC, policy_from: ours,            test_filter: false}
  masac_mpc:  {label: MASAC (with MPC),  algo: masac, critic: mlp,    train_filter: true,  test_filter: true}
  maddpg_mpc: {label: MADDPG (with MPC), algo: maddpg,                train_filter: true,  test_filter: true}
evaluation:                       # Sec. 4.6.2-4.6.6 test protocols
  goal_trials: 1000               # Tables 4.1 / 4.2: 1,000 single-goal trials
  target_timeout_steps: 200       # Table 4.6: 200 steps (10 s at 20 Hz) per target, then a timeout
  stuck_ends_trial: false         # Table 4.6 note: only the timeout ends a target (true: stuck ends a trial)
  static_counts: [4, 5, 6, 7, 8]  # Table 4.3: 4-8 static obstacles of mixed shapes
  dynamic_counts: [3, 4]          # Table 4.3: 3 and 4 dynamic obstacles
  obstacle_trials: 1000           # thesis silent for Table 4.3: the 1,000 trials of Tables 4.1/4.2
  spath_paths: 8                  # Table 4.4: eight S-shaped paths of 18 targets (env spath_targets: 18 x
                                  # 200 steps x 0.05 s = 180 s: the count Table 4.4's 162.7 / 164.9 s fit)
  spath_starts: 15                # Table 4.4: 15 starts per path
  config_trials: 2                # Table 4.5: each configuration tested twice
  team_sizes: [3, 4, 5, 6, 7, 8]  # Table 4.8
  team_episodes: 100              # Table 4.8: 100 episodes per team size
  seed: 4000                      # open: a fixed seed for the trial draws, so every method meets the same trials
budget_overrides:
  smoke:                          # CI: every method x suite x code path, a handful of trials
    filter: {jit: false}          # a 300-step run would spend longer compiling than solving
    dmpc: {jit: false}
    evaluation: {goal_trials: 2, obstacle_trials: 1, spath_paths: 1, spath_starts: 1, config_trials: 1,
                 team_episodes: 1, target_timeout_steps: 20, static_counts: [4], dynamic_counts: [3],
                 team_sizes: [3, 8]}
  quick:                          # a 2-core laptop: the tables' suites in minutes per method
    evaluation: {goal_trials: 100, obstacle_trials: 20, spath_paths: 8, spath_starts: 2, team_episodes: 20}
palette: {ours: "#0072B2", att: "#D55E00", masac: "#009E73", maddpg: "#CC79A7", dmpc: "#000000",
          ours_nompc: "#56B4E9", masac_mpc: "#E69F00", maddpg_mpc: "#F0E442"}
