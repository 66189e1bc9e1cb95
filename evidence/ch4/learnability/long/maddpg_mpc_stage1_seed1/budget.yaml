# issue 18 learnability run (2026-12-25, second session): ch4 quick settings, 300k steps cap, seeds 0 and 1 side by side, resumable across sessions
budget: quick
chapters:
  ch4:
    method_config: chapters/ch4_formation/configs/ch4.yaml
    env_version: v0
    train_gpus: 0
    train_steps_per_s:
      default: 5
    budgets:
      quick:
        total_timesteps: 300000
        seeds:
        - 0
        - 1
        - 2
        learning_starts: 2000
        log_every: 500
        eval_every: 5000
        eval_episodes: 1
        checkpoint_every: 5000
        max_episode_steps: 500
        buffer_size: 300000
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
