# Workflow config: the budget level in force and, per chapter, its budget levels and figure contents.
# Select a level with `--config budget=smoke|quick|paper` (quick is the default).
budget: quick

chapters:
  ch6:
    method_config: chapters/ch6_regulator/configs/ch6.yaml
    env_version: v1                      # the thesis uses Safety*Velocity-v1 (Sec. 6.5.7)
    train_gpus: 0                        # set 1 on a GPU cluster; runs use the GPU when present (device=auto)
    budgets:
      smoke:                             # CI: every method x task runs end to end in seconds
        total_timesteps: 300
        seeds: [0]
        learning_starts: 100
        log_every: 50
        eval_every: 150
        eval_episodes: 1
        checkpoint_every: 150
        max_episode_steps: 100           # so short runs finish episodes and log a return
        buffer_size: 10000
      quick:                             # a 2-core laptop: Fig. 6.3 in about 75 minutes
        total_timesteps: 10000
        seeds: [0, 1]
        learning_starts: 1000
        log_every: 500
        eval_every: 2500
        eval_episodes: 1
        checkpoint_every: 2500
        buffer_size: 100000
      paper:                             # thesis Sec. 6.5: 1M env steps, 3 seeds
        total_timesteps: 1000000
        seeds: [0, 1, 2]
        learning_starts: 10000           # thesis silent; the common MuJoCo warm-up for SAC/TD3
        log_every: 5000
        eval_every: 25000
        eval_episodes: 5
        checkpoint_every: 50000
    figures:
      fig6_3:
        methods: [sac_reg, td3_reg]      # the baselines (issue: chapter 6 complete) slot in here
        tasks: [Ant, HalfCheetah, Swimmer, Walker2d, Humanoid]
      fig6_5:                            # Sec. 6.5.5: default = lambda 0.0015, beta 10 (shared with fig6_3)
        methods: [sac_reg]
        tasks: [Ant]
        variants: [default, regulator.lam=1e-05, regulator.lam=0.05, regulator.lam=0.25, regulator.lam=1.0,
                   regulator.beta=5, regulator.beta=15, regulator.beta=30, regulator.beta=50]
      fig6_6:                            # Sec. 6.5.6: element-wise (shared with fig6_3) vs scalar regulation
        methods: [sac_reg, sac_reg_scalar]
        tasks: [Ant, HalfCheetah, Swimmer, Walker2d, Humanoid]
      fig6_7:                            # Sec. 6.5.7: actuation of the trained SAC-Reg Ant run (first seed)
        methods: [sac_reg]
        tasks: [Ant]
      table6_1:                          # Sec. 6.5.4.1: ours (first) vs the baselines; SRCPO still to come
        methods: [sac_reg, ppo_pid, simmer, seditor, respo]
        tasks: [Ant, HalfCheetah, Swimmer, Walker2d, Humanoid]
      table6_2:
        methods: [td3_reg, ppo_pid, simmer, seditor, respo]
        tasks: [Ant, HalfCheetah, Swimmer, Walker2d, Humanoid]
      table6_3:                          # Sec. 6.5.8: obs + action noise (sigma 0 is the fig6_3 run)
        methods: [sac_reg]
        tasks: [Ant]
        variants: [default, noise=0.025, noise=0.05, noise=0.1]
