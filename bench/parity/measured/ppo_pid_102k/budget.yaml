budget: quick
max_job_minutes: null
segment_margin_minutes: 10
runs_per_gpu: 1
chapters:
  ch6:
    method_config: chapters/ch6_regulator/configs/ch6.yaml
    env_version: v1
    train_gpus: 0
    train_steps_per_s:
      default: 15
      sac_reg: 10
      sac_reg_scalar: 10
      td3_reg: 11
      seditor: 7
      ppo_pid: 50
      simmer: 50
      respo: 50
      srcpo: 15
    budgets:
      smoke:
        total_timesteps: 300
        seeds:
        - 0
        learning_starts: 100
        log_every: 50
        eval_every: 150
        eval_episodes: 1
        checkpoint_every: 150
        max_episode_steps: 100
        buffer_size: 10000
      quick:
        total_timesteps: 10000
        seeds:
        - 0
        learning_starts: 1000
        log_every: 500
        eval_every: 2500
        eval_episodes: 1
        checkpoint_every: 2500
        buffer_size: 100000
        task_overrides:
          BiGlucose:
            total_timesteps: 10000
          CSTR:
            total_timesteps: 15000
            log_every: 300
            eval_every: 3000
            checkpoint_every: 3000
      paper:
        total_timesteps: 102400
        seeds:
        - 0
        - 1
        - 2
        - 3
        - 4
        learning_starts: 10000
        log_every: 2048
        eval_every: 102400
        eval_episodes: 1
        checkpoint_every: 102400
    figures:
      fig6_3:
        methods:
        - sac_reg
        - td3_reg
        - ppo_pid
        - simmer
        - srcpo
        - respo
        - seditor
        tasks:
        - Ant
        - HalfCheetah
        - Swimmer
        - Walker2d
        - Humanoid
      fig6_4:
        methods:
        - sac_reg
        - seditor
        - simmer
        - srcpo
        - ppo_pid
        tasks:
        - BiGlucose
        - CSTR
      fig6_5:
        methods:
        - sac_reg
        tasks:
        - Ant
        variants:
        - default
        - regulator.lam=1e-05
        - regulator.lam=0.05
        - regulator.lam=0.25
        - regulator.lam=1.0
        - regulator.beta=5
        - regulator.beta=15
        - regulator.beta=30
        - regulator.beta=50
      fig6_6:
        methods:
        - sac_reg
        - sac_reg_scalar
        tasks:
        - Ant
        - HalfCheetah
        - Swimmer
        - Walker2d
        - Humanoid
      fig6_7:
        methods:
        - sac_reg
        tasks:
        - Ant
      table6_1:
        methods:
        - sac_reg
        - ppo_pid
        - simmer
        - srcpo
        - respo
        - seditor
        tasks:
        - Ant
        - HalfCheetah
        - Swimmer
        - Walker2d
        - Humanoid
      table6_2:
        methods:
        - td3_reg
        - ppo_pid
        - simmer
        - srcpo
        - respo
        - seditor
        tasks:
        - Ant
        - HalfCheetah
        - Swimmer
        - Walker2d
        - Humanoid
      table6_3:
        methods:
        - sac_reg
        tasks:
        - Ant
        variants:
        - default
        - noise=0.025
        - noise=0.05
        - noise=0.1
  ch3:
    method_config: chapters/ch3_mpc_guidance/configs/ch3.yaml
    env_version: v0
    train_gpus: 0
    train_steps_per_s:
      default: 40
    budgets:
      smoke:
        total_timesteps: 300
        seeds:
        - 0
        learning_starts: 100
        log_every: 50
        eval_every: 150
        eval_episodes: 1
        checkpoint_every: 150
        max_episode_steps: 60
        buffer_size: 10000
      quick:
        total_timesteps: 40000
        seeds:
        - 0
        learning_starts: 4000
        log_every: 1000
        eval_every: 10000
        eval_episodes: 1
        checkpoint_every: 10000
        buffer_size: 100000
      paper:
        total_timesteps: 7000000
        seeds:
        - 0
        - 1
        - 2
        - 3
        - 4
        learning_starts: 4000
        log_every: 5000
        eval_every: 100000
        eval_episodes: 3
        checkpoint_every: 100000
    figures:
      fig3_5a:
        methods:
        - sac
        - mpc_sac
        tasks:
        - static
      fig3_5b:
        methods:
        - sac
        - mpc_sac
        tasks:
        - dynamic
      fig3_5c:
        methods:
        - mpc_sac
        tasks:
        - static
        variants:
        - selector.eps0=0.05
        - selector.eps0=0.15
        - default
        - selector.eps0=0.5
        - selector.eps0=0.75
        - selector.eps0=1.0
      table3_3_static:
        methods:
        - sac
        - mpc_sac
        - td3
        - mpc_td3
        - gps
        tasks:
        - static
      table3_3_dynamic:
        methods:
        - sac
        - mpc_sac
        - gps
        tasks:
        - dynamic
      table3_3_generalization:
        methods:
        - mpc_sac
        tasks:
        - generalization
      table3_3_sim2real:
        methods:
        - mpc_sac
        tasks:
        - sim2real
  ch5:
    method_config: chapters/ch5_shield/configs/ch5.yaml
    env_version: v0
    train_gpus: 0
    train_steps_per_s:
      default: 8
    budgets:
      smoke:
        total_timesteps: 300
        seeds:
        - 0
        learning_starts: 200
        log_every: 50
        eval_every: 300
        eval_episodes: 1
        checkpoint_every: 300
        max_episode_steps: 100
        buffer_size: 10000
      quick:
        total_timesteps: 15000
        seeds:
        - 0
        learning_starts: 1000
        log_every: 500
        eval_every: 5000
        eval_episodes: 1
        checkpoint_every: 5000
        buffer_size: 100000
      paper:
        total_timesteps: 1000000
        seeds:
        - 0
        - 1
        - 2
        learning_starts: 10000
        log_every: 5000
        eval_every: 50000
        eval_episodes: 1
        checkpoint_every: 50000
    figures:
      fig5_3:
        methods:
        - ours
        - sac
        - sac_lag
        - sac_pid
        - mpc_tuned
        tasks:
        - a
        - b
        - c
      fig5_4:
        methods:
        - ours
        - ours_goal
        tasks:
        - a
      fig5_5:
        methods:
        - ours
        tasks:
        - a
      table5_failures:
        methods:
        - mpc_tuned
        - ours
        tasks:
        - a
        - b
        - c
  ch4:
    method_config: chapters/ch4_formation/configs/ch4.yaml
    env_version: v0
    train_gpus: 0
    train_steps_per_s:
      default: 5
    budgets:
      smoke:
        total_timesteps: 300
        seeds:
        - 0
        learning_starts: 200
        log_every: 50
        eval_every: 300
        eval_episodes: 1
        checkpoint_every: 300
        max_episode_steps: 100
        buffer_size: 10000
      quick:
        total_timesteps: 12000
        seeds:
        - 0
        learning_starts: 2000
        log_every: 500
        eval_every: 5000
        eval_episodes: 1
        checkpoint_every: 5000
        max_episode_steps: 500
        buffer_size: 100000
      paper:
        total_timesteps: 6000000
        total_episodes: 4000
        seeds:
        - 0
        - 1
        - 2
        learning_starts: 2000
        log_every: 5000
        eval_every: 100000
        eval_episodes: 1
        checkpoint_every: 100000
        max_episode_steps: 1500
    figures:
      fig4_5:
        methods:
        - ours
        - att
        tasks:
        - stage1
        - stage2
      fig4_6:
        methods:
        - ours
        tasks:
        - stage1
        - stage2
      table4_1:
        methods:
        - ours
        - masac
        - maddpg
        - dmpc
        - ours_nompc
        - masac_mpc
        - maddpg_mpc
        tasks:
        - goal_empty
      table4_2:
        methods:
        - ours
        - masac
        - maddpg
        - dmpc
        - ours_nompc
        - masac_mpc
        - maddpg_mpc
        tasks:
        - goal_cylinders
      table4_3:
        methods:
        - ours
        tasks:
        - obstacles
      table4_4:
        methods:
        - ours
        - masac
        - maddpg
        - dmpc
        - ours_nompc
        - masac_mpc
        - maddpg_mpc
        tasks:
        - spath
      table4_5:
        methods:
        - ours
        - masac
        tasks:
        - configs
      table4_8:
        methods:
        - ours
        tasks:
        - teams
