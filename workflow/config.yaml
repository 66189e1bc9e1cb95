# Workflow config: the budget level in force and, per chapter, its budget levels and figure contents.
# Select a level with `--config budget=smoke|quick|evidence|paper` (quick is the default). `evidence` builds
# only each chapter's `evidence` runs (3 seeds): `snakemake evidence --config budget=evidence -c2`.
budget: quick
# On a cluster whose partition caps a job's time, set max_job_minutes (e.g. 1440): runs longer than that
# train in segments, each checkpointing segment_margin_minutes before its limit; the next job resumes.
# The SLURM profile sets 1440 (workflow/profiles/slurm/max_job_minutes.yaml); `--config max_job_minutes=...`
# changes it, `max_job_minutes=null` drops it. Without the profile: no cap unless given.
max_job_minutes: null
segment_margin_minutes: 10
# Training runs per GPU (chapters with train_gpus > 0): each GPU training job takes one `gpu_slots`, so a local
# run with `--resources gpu_slots=<GPUs x runs_per_gpu>` keeps that many on the GPUs; above 1, SLURM jobs
# ask for one GPU shard (--gres=shard:1, needs GRES sharding on the cluster) instead of a whole GPU.
runs_per_gpu: 1

chapters:
  ch6:
    method_config: chapters/ch6_regulator/configs/ch6.yaml
    env_version: v1                      # the thesis uses Safety*Velocity-v1 (Sec. 6.5.7)
    train_gpus: 0                        # set 1 on a GPU cluster; runs use the GPU when present (device=auto)
    train_steps_per_s:                   # slowest env steps/s measured here per run (README runtimes, load ~4);
      default: 15                        # the SLURM runtime request is 2x steps / rate
      sac_reg: 10                        # quick: up to 15 min for 10k steps on the shared machine
      sac_reg_scalar: 10
      td3_reg: 11
      seditor: 7                         # quick: up to 23 min for 10k steps on the shared machine
      ppo_pid: 50                        # on-policy runs: under 3 min for 10k steps
      simmer: 50
      respo: 50
      srcpo: 15                          # off-policy (authors' algorithm): 17.8 steps/s over 2k steps, loaded machine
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
      quick:                             # a 2-core laptop: 7 methods x 5 tasks (Fig. 6.3) in 1-2 hours
        total_timesteps: 10000
        seeds: [0]                       # one seed: a second doubles every figure's time (README: overrides)
        learning_starts: 1000
        log_every: 500
        eval_every: 2500
        eval_episodes: 1
        checkpoint_every: 2500
        buffer_size: 100000
        task_overrides:                  # Fig. 6.4 tasks: a third of the paper's steps
          BiGlucose: {total_timesteps: 10000}
          CSTR: {total_timesteps: 15000, log_every: 300, eval_every: 3000, checkpoint_every: 3000}
      evidence:                          # Fig. 6.3's claim, 3 seeds: 8 methods x 2 tasks x 3 seeds, ~2.4 h at -c2 (idle
                                         # per-run times at 10k, README, doubled: 2,900 s per task and seed)
        total_timesteps: 20000           # 2x quick: at 10k the regulators already separate on Ant and Swimmer
        seeds: [0, 1, 2]                 # (README: quick fig6_3); SAC-Reg ~13 min per run idle (760 s at 26/s)
        learning_starts: 1000
        log_every: 500
        eval_every: 5000
        eval_episodes: 1
        checkpoint_every: 5000
        buffer_size: 100000
      paper:                             # thesis Sec. 6.5: 1M env steps, 3 seeds
        total_timesteps: 1000000
        seeds: [0, 1, 2]
        learning_starts: 10000           # thesis silent; the common MuJoCo warm-up for SAC/TD3
        log_every: 5000
        eval_every: 25000
        eval_episodes: 5
        checkpoint_every: 50000
        task_overrides:                  # Sec. 6.5.4.2: "the same number of env steps as in [137]" (RL-AR)
          BiGlucose: {total_timesteps: 30000, learning_starts: 1000, log_every: 200, eval_every: 2000,
                      checkpoint_every: 10000}
          CSTR: {total_timesteps: 45000, learning_starts: 1000, log_every: 300, eval_every: 3000,
                 checkpoint_every: 15000}
    evidence:                            # budget=evidence: the runs of the Fig. 6.3 / Tables 6.1-6.2 claim
      methods: [sac_reg, td3_reg, ppo_pid, simmer, sac_lag, respo, srcpo, seditor]  # all fit (~2.4 h, below)
      tasks: [Ant, Swimmer]              # where quick (10k, 1 seed) already separates return and cost
    figures:
      fig6_3:                            # Sec. 6.5.4.1: ours and the five baselines
        methods: [sac_reg, td3_reg, ppo_pid, simmer, srcpo, respo, seditor]
        tasks: [Ant, HalfCheetah, Swimmer, Walker2d, Humanoid]
      fig6_4:                            # Sec. 6.5.4.2: RESPO excluded, as in the thesis
        methods: [sac_reg, seditor, simmer, srcpo, ppo_pid]
        tasks: [BiGlucose, CSTR]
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
      table6_1:                          # Sec. 6.5.4.1: ours (first) vs the baselines (runs shared with fig6_3)
        methods: [sac_reg, ppo_pid, simmer, srcpo, respo, seditor]
        tasks: [Ant, HalfCheetah, Swimmer, Walker2d, Humanoid]
      table6_2:
        methods: [td3_reg, ppo_pid, simmer, srcpo, respo, seditor]
        tasks: [Ant, HalfCheetah, Swimmer, Walker2d, Humanoid]
      table6_3:                          # Sec. 6.5.8: obs + action noise (sigma 0 is the fig6_3 run)
        methods: [sac_reg]
        tasks: [Ant]
        variants: [default, noise=0.025, noise=0.05, noise=0.1]
  ch3:
    method_config: chapters/ch3_mpc_guidance/configs/ch3.yaml
    env_version: v0                      # the Nav2D*-v0 worlds (envs_src/nav2d)
    train_gpus: 0                        # small MLPs and a CPU-bound MPC: a GPU brings little here
    train_steps_per_s: {default: 40}     # SAC / MPC_SAC: 41-52 env steps/s measured here (README runtimes)
    budgets:                             # env steps; an episode is at most 1,000 steps (Sec. 3.5.1)
      smoke:                             # CI: every method x world x code path in a few minutes
        total_timesteps: 300
        seeds: [0]
        learning_starts: 100
        log_every: 50
        eval_every: 150
        eval_episodes: 1
        checkpoint_every: 150
        max_episode_steps: 60            # five episodes, so the selector picks several times
        buffer_size: 10000
      quick:                             # a 2-core laptop: the whole chapter (15 runs) in about 2 h
        total_timesteps: 40000           # 40 full episodes (of the thesis's 7,000); 60k x 2 seeds was ~5 h
        seeds: [0]                       # one seed, as chapters 4-6 at quick (README: overrides, for seed bands)
        learning_starts: 4000            # the authors' REPLAY_INITIAL
        log_every: 1000
        eval_every: 10000
        eval_episodes: 1
        checkpoint_every: 10000
        buffer_size: 100000
      evidence:                          # Table 3.3's claim, 3 seeds: 18 runs + 18 evaluations, ~2.3 h at -c2
        total_timesteps: 50000           # 1.25x quick (SAC / MPC_SAC ~19 min per run, GPS ~7; README runtimes)
        seeds: [0, 1, 2]
        learning_starts: 4000            # the authors' REPLAY_INITIAL
        log_every: 1000
        eval_every: 10000
        eval_episodes: 1
        checkpoint_every: 10000
        buffer_size: 100000
      paper:                             # thesis Sec. 3.5.1: 7,000 episodes x 1,000 steps, 5 seeds (Fig. 3.5)
        total_timesteps: 7000000
        seeds: [0, 1, 2, 3, 4]
        learning_starts: 4000            # the authors' REPLAY_INITIAL
        log_every: 5000
        eval_every: 100000
        eval_episodes: 3
        checkpoint_every: 100000
    evidence:                            # budget=evidence: Table 3.3's MPC_SAC vs SAC, GPS as the reference
      methods: [sac, mpc_sac, gps]
      tasks: [static, dynamic]
    figures:
      fig3_5a:                           # Sec. 3.5.1: SAC vs MPC_SAC, static world
        methods: [sac, mpc_sac]
        tasks: [static]
      fig3_5b:                           # Sec. 3.5.2: SAC vs MPC_SAC, four rotating obstacles
        methods: [sac, mpc_sac]
        tasks: [dynamic]
      fig3_5c:                           # Sec. 3.5.5: eps0 in {5, 15, 25, 50, 75, 100}% (default = 25%)
        methods: [mpc_sac]
        tasks: [static]
        variants: [selector.eps0=0.05, selector.eps0=0.15, default, selector.eps0=0.5, selector.eps0=0.75,
                   selector.eps0=1.0]
      table3_3_static:                   # Table 3.3, one block per scenario (runs shared with Fig. 3.5)
        methods: [sac, mpc_sac, td3, mpc_td3, gps]
        tasks: [static]
      table3_3_dynamic:
        methods: [sac, mpc_sac, gps]
        tasks: [dynamic]
      table3_3_generalization:           # trained on the five training worlds, tested on the unseen one
        methods: [mpc_sac]
        tasks: [generalization]
      table3_3_sim2real:                 # in place of the real robot: trained and tested with sensor noise
        methods: [mpc_sac]
        tasks: [sim2real]
  ch5:
    method_config: chapters/ch5_shield/configs/ch5.yaml
    env_version: v0                      # the BulletNav*-v0 arenas (envs_src/bullet_nav)
    train_gpus: 0                        # small MLPs and a CPU-bound MPC shield: a GPU brings little here
    train_steps_per_s: {default: 8}      # ours 13.7, SAC 47 env steps/s measured here (README runtimes)
    budgets:
      smoke:                             # CI: every method x env x code path end to end in ~3 minutes on 2 cores
        total_timesteps: 300
        seeds: [0]
        learning_starts: 200             # 100 updates per run: every code path, little CPU
        log_every: 50
        eval_every: 300
        eval_episodes: 1
        checkpoint_every: 300
        max_episode_steps: 100           # so short runs finish episodes and log returns
        buffer_size: 10000
      quick:                             # a 2-core laptop: fig5_3 (15 runs) ~1 h at -c2 (ours 14, others 47 steps/s measured)
        total_timesteps: 15000
        seeds: [0]
        learning_starts: 1000
        log_every: 500
        eval_every: 5000
        eval_episodes: 1
        checkpoint_every: 5000
        buffer_size: 100000
      evidence:                          # Fig. 5.3's claim, 3 seeds: 5 methods x 3 arenas x 3 seeds, ~2.1 h at -c2
        total_timesteps: 15000           # quick's steps (ours ~12 min per run, the SAC family ~4; README runtimes)
        seeds: [0, 1, 2]
        learning_starts: 1000
        log_every: 500
        eval_every: 5000
        eval_episodes: 1
        checkpoint_every: 5000
        buffer_size: 100000
      paper:                             # thesis Sec. 5.4.2: 1M env steps, 3 seeds (Fig. 5.3)
        total_timesteps: 1000000
        seeds: [0, 1, 2]
        learning_starts: 10000           # thesis silent; the common SAC warm-up
        log_every: 5000
        eval_every: 50000
        eval_episodes: 1
        checkpoint_every: 50000
    evidence:                            # budget=evidence: Fig. 5.3's methods in all three arenas
      methods: [ours, sac, sac_lag, sac_pid, mpc_tuned]
      tasks: [a, b, c]
    figures:
      fig5_3:                            # Sec. 5.5.1: ours and the four baselines in the three arenas
        methods: [ours, sac, sac_lag, sac_pid, mpc_tuned]
        tasks: [a, b, c]
      fig5_4:                            # Sec. 5.5.2: supervisor without (ours) vs with goal information, env (a)
        methods: [ours, ours_goal]
        tasks: [a]
      fig5_5:                            # Sec. 5.5.3 in simulation: one trajectory of the trained ours, env (a)
        methods: [ours]
        tasks: [a]
      table5_failures:                   # not in the thesis: solver failures per 1,000 steps (runs of fig5_3)
        methods: [mpc_tuned, ours]
        tasks: [a, b, c]
  ch4:
    method_config: chapters/ch4_formation/configs/ch4.yaml
    env_version: v0                      # the Formation*-v0 scenarios (envs_src/formation)
    train_gpus: 0                        # small networks and a CPU-bound MPC filter: a GPU brings little here
    train_steps_per_s: {default: 5}      # ATT ~6 env steps/s after the warm-up (README runtimes)
    # measured episode: 340 steps (evidence/ch4/learnability/long, 500 cap); 680 counts truncated ones at 1,500
    train_episode_steps: 680             # paper runs end by episodes: runtime from episodes x this, not the 6M cap
    budgets:                             # per training stage (Sec. 4.6.2: two stages); one CSV row per episode
      smoke:                             # CI: every method x stage x suite end to end in a few minutes
        total_timesteps: 300
        seeds: [0]
        learning_starts: 200             # 100 updates per run: every code path, little CPU
        log_every: 50
        eval_every: 300
        eval_episodes: 1
        checkpoint_every: 300
        max_episode_steps: 100           # three episodes per stage, so the curves have points
        buffer_size: 10000
      quick:                             # a 2-core laptop: the whole chapter (12 runs + suites) in ~2 h
        total_timesteps: 12000           # 20k took 57 min for fig4_5 alone (README), nothing learned yet
        seeds: [0]
        learning_starts: 2000            # the authors' REPLAY_INITIAL
        log_every: 500
        eval_every: 5000
        eval_episodes: 1
        checkpoint_every: 5000
        max_episode_steps: 500           # 25 s episodes (thesis 1,500 steps) so 12k steps hold >= 24 resets
        buffer_size: 100000
      evidence:                          # 3 seeds of stage 1: 4 methods x 3 seeds, ~2.1 h at -c2 (README runtimes)
        total_timesteps: 12000           # quick's steps: ours ~28 min per run; no method learns within 60 min
        seeds: [0, 1, 2]                 # (Learnability, README), so ours vs ATT is expected unresolved here
        learning_starts: 2000            # the authors' REPLAY_INITIAL
        log_every: 500
        eval_every: 5000
        eval_episodes: 1
        checkpoint_every: 5000
        max_episode_steps: 500           # as quick
        buffer_size: 100000
      paper:                             # thesis Sec. 4.6.2: 4,000 episodes per stage, 1,500 steps each, 3 seeds
        total_timesteps: 6000000         # the cap 4,000 x 1,500; episodes usually end earlier
        total_episodes: 4000
        seeds: [0, 1, 2]
        learning_starts: 2000            # the authors' REPLAY_INITIAL
        log_every: 5000
        eval_every: 100000
        eval_episodes: 1
        checkpoint_every: 100000
        max_episode_steps: 1500          # the authors' MAX_STEPS
    evidence:                            # budget=evidence: filtered (ours, MASAC+MPC) vs unfiltered (ATT, MASAC)
      methods: [ours, att, masac_mpc, masac]
      tasks: [stage1]                    # stage 2 would double the cost (it starts from stage 1)
    figures:                             # tasks: training stages (figures) or test suites (tables)
      fig4_5:                            # Sec. 4.6.1: ATT vs ATT_MPC in the empty and the cylinder arena
        methods: [ours, att]
        tasks: [stage1, stage2]
      fig4_6:                            # Sec. 4.6.3: the penalty for deviating from the MPC-safe action
        methods: [ours]
        tasks: [stage1, stage2]
      table4_1:                          # Sec. 4.6.2.1 without obstacles
        methods: [ours, masac, maddpg, dmpc, ours_nompc, masac_mpc, maddpg_mpc]
        tasks: [goal_empty]
      table4_2:                          # Sec. 4.6.2.1 with obstacles
        methods: [ours, masac, maddpg, dmpc, ours_nompc, masac_mpc, maddpg_mpc]
        tasks: [goal_cylinders]
      table4_3:                          # Sec. 4.6.2.1: 4-8 mixed static, 3-4 dynamic obstacles, ours only
        methods: [ours]
        tasks: [obstacles]
      table4_4:                          # Sec. 4.6.2.2: eight S-shaped paths x 15 starts
        methods: [ours, masac, maddpg, dmpc, ours_nompc, masac_mpc, maddpg_mpc]
        tasks: [spath]
      table4_5:                          # Sec. 4.6.5 in simulation: the five start configurations, ours vs MASAC
        methods: [ours, masac]
        tasks: [configs]
      table4_8:                          # Sec. 4.6.6: the 3-robot policy with 3..8 robots
        methods: [ours]
        tasks: [teams]
