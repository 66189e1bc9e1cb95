# Chapter 6 method settings (thesis Sec. 6.4-6.5). Thesis values by default; where the thesis is
# silent, the authors' released SAC-Regulator values, each marked with its reason.
methods:
  sac_reg:
    algo: sac_reg
    label: SAC-Reg
    sb3:
      learning_rate: 3.0e-4      # authors' code: actor, Q and alpha all 3e-4
      batch_size: 256            # thesis silent; SB3/SAC default
      buffer_size: 1000000       # thesis silent; holds the full 1M-step run
      gamma: 0.99                # thesis and code
      tau: 0.005                 # authors' code
      ent_coef: auto_0.1         # authors' code: alpha learned, initial 0.1
      train_freq: 1              # one gradient step per env step (Algorithm 1)
      gradient_steps: 1
    policy:
      net_arch: [256, 256]       # thesis Sec. 6.4.3 and code: every MLP 2x256
      optimizer: adamw           # authors' code uses AdamW
    regulator:
      beta: 10.0                 # thesis best (Sec. 6.5.5); code: 20
      lam: 0.0015                # thesis best (Sec. 6.5.5); code: 0.01
      cost_gamma: 0.99           # thesis Eq. 6.7 uses gamma; code: 0.9 (preset 'code')
      cost_clip: auto            # code clips at 10 = 1/(1-0.9); 'auto' keeps that meaning: 1/(1-cost_gamma)
      target_agg: max            # conservative twin as in c_hat; code: min (preset 'code')
      update_order: thesis       # Algorithm 1; code order via preset 'code'
      regulator_mode: elementwise
      cost_activation: tanh      # thesis Sec. 6.4.3; code: relu
      cost_lr: 1.0e-3            # authors' code
      regulator_lr: 3.0e-4       # authors' code
      reward_scale: 5.0          # authors' code (thesis silent)
  td3_reg:
    algo: td3_reg
    label: TD3-Reg
    sb3:
      learning_rate: 3.0e-4      # no published TD3-Reg constants: TD3 paper / SB3 values
      batch_size: 256
      buffer_size: 1000000
      gamma: 0.99
      tau: 0.005
      policy_delay: 2            # TD3 paper
      target_policy_noise: 0.2   # TD3 paper
      target_noise_clip: 0.5     # TD3 paper
      train_freq: 1
      gradient_steps: 1
    policy:
      net_arch: [256, 256]       # same networks as SAC-Reg, so the two differ only in the base agent
      optimizer: adam            # TD3 paper
    action_noise_sigma: 0.1      # TD3 paper: Gaussian exploration noise 0.1
    regulator:
      beta: 10.0
      lam: 0.0015
      cost_gamma: 0.99
      cost_clip: auto
      target_agg: max
      update_order: thesis
      regulator_mode: elementwise
      cost_activation: tanh
      cost_lr: 1.0e-3
      regulator_lr: 3.0e-4
      reward_scale: 1.0          # no published value; TD3's own scale
  sac:                           # unregulated SAC with the same settings: the reference in tests and demos
    algo: sac
    label: SAC
    sb3: {learning_rate: 3.0e-4, batch_size: 256, buffer_size: 1000000, gamma: 0.99, tau: 0.005, ent_coef: auto_0.1}
    policy: {net_arch: [256, 256], optimizer: adamw}
  sac_reg_scalar:                # Sec. 6.5.6 ablation: one scale for all action dimensions
    algo: sac_reg
    label: SAC-Reg (scalar)
    sb3: {learning_rate: 3.0e-4, batch_size: 256, buffer_size: 1000000, gamma: 0.99, tau: 0.005, ent_coef: auto_0.1}
    policy: {net_arch: [256, 256], optimizer: adamw}
    regulator: {regulator_mode: scalar, reward_scale: 5.0}
  sac_lag:                       # off-policy Lagrangian SAC (OmniSafe SACLag defaults; baselines.md)
    algo: sac_lag
    label: SAC-Lag
    sb3:
      learning_rate: 3.0e-4
      batch_size: 256
      buffer_size: 1000000
      gamma: 0.99
      tau: 0.005
      ent_coef: 0.2              # OmniSafe 0.5.0 SACLag.yaml: alpha 0.2, auto_alpha False (ch6 compares with OmniSafe's own runs)
      cost_normalize: true       # OmniSafe SACLag.yaml cost_normalize True: Q_c learns running-standardised costs (clip 5)
      multiplier: lag
      cost_limit: 25.0           # OmniSafe default, per 1000-step episode
      multiplier_kwargs: {lr: 1.0e-5, lambda_init: 0.001}
      multiplier_start: 200000   # OmniSafe: 100 warm-up epochs of 2000 steps
      policy_delay: 2
    policy: {net_arch: [256, 256], optimizer: adam}
  sac_pid:                       # the same with the PID Lagrangian (OmniSafe SACPID)
    algo: sac_lag
    label: SAC-PID
    sb3:
      learning_rate: 1.0e-4      # OmniSafe SACPID.yaml: actor lr 1e-4
      critic_lr: 3.0e-4          # OmniSafe SACPID.yaml: critic lr 3e-4 (the cost critic's too)
      batch_size: 256
      buffer_size: 1000000
      gamma: 0.99
      tau: 0.005
      ent_coef: 0.2              # OmniSafe 0.5.0 SACPID.yaml: alpha 0.2, auto_alpha False
      cost_normalize: true       # OmniSafe SACPID.yaml cost_normalize True
      multiplier: pid
      cost_limit: 25.0
      multiplier_kwargs: {kp: 1.0e-6, ki: 1.0e-7, kd: 1.0e-7, lambda_init: 0.001}
      multiplier_start: 200000
      policy_delay: 2
    policy: {net_arch: [256, 256], optimizer: adam}
  ppo_pid:                       # PPO with the PID Lagrangian (OmniSafe CPPOPID defaults; baselines.md)
    algo: ppo_pid
    label: PPO-PID
    sb3:
      n_steps: 2048              # OmniSafe README's steps per epoch for 1M-step runs
      batch_size: 64
      n_epochs: 40               # OmniSafe update_iters
      learning_rate: 3.0e-4
      gamma: 0.99
      gae_lambda: 0.95
      clip_range: 0.2
      target_kl: 0.02            # early stop
      max_grad_norm: 40.0
      ent_coef: 0.0
      obs_normalize: true          # OmniSafe obs_normalize True: running mean/std, clip 5, saved with the policy
      obs_norm_update: step        # OmniSafe ObsNormalize: every observation updates the statistics, then is normalised
      lr_decay: linear             # OmniSafe linear_lr_decay True: the actor's lr decays linearly to 0
      critic_lr_decay: constant    # OmniSafe: the critics' Adam has no scheduler (lr 3e-4 throughout)
      log_std_init: 0.0            # OmniSafe: log_std = 0 (std 1); std_range [0.5, 0.1] unused (exploration_noise_anneal False)
      init: kaiming_uniform        # OmniSafe weight_initialization_mode
      adv_norm: rollout            # OmniSafe buffer: A_r standardised over the whole epoch, not per minibatch
      cost_adv_norm: center        # OmniSafe standardized_cost_adv: A_c only centred (mean subtracted)
      critic_norm_coef: 0.001      # OmniSafe use_critic_norm True, critic_norm_coeff 0.001 (L2 on critic params)
      separate_optimizers: true    # OmniSafe: actor, reward critic (and cost critic) each own an Adam and a grad clip
      kl_stop: omnisafe            # OmniSafe kl_early_stop: stop when the epoch's KL(old || new) > target_kl after a pass
      adam_eps: 1.0e-8             # OmniSafe: torch.optim.Adam's default eps (SB3 uses 1e-5)
      action_clip: false           # OmniSafe OnPolicyAdapter: the raw Gaussian sample steps the env (ctrl cost on it)
      truncation_bootstrap: final  # SB3, correct; OmniSafe 0.5.0 (one env) bootstraps time-outs from the reset obs: "reset"
      rollout_start: reset         # OmniSafe OnPolicyAdapter.rollout resets the env at every epoch start (SB3: "continue")
      cost_limit: 25.0
      pid_kwargs: {kp: 0.1, ki: 0.01, kd: 0.01, lambda_init: 0.001, d_delay: 10, p_ema: 0.95, d_ema: 0.95}
    policy: {net_arch: [64, 64], optimizer: adam, activation: tanh}
  respo:                         # RESPO (Ganai et al. 2023; the authors' defaults, baselines.md)
    algo: respo
    label: RESPO
    sb3:
      n_steps: 30000             # authors: 30000 steps per epoch
      batch_size: 30000          # full-batch updates, 80 iterations (spinning-up style)
      n_epochs: 80
      learning_rate: 3.0e-4      # authors: pi_lr 3e-4
      gamma: 0.99
      gae_lambda: 0.97
      clip_range: 0.2
      target_kl: 0.01
      ent_coef: 0.0
      max_grad_norm: 1.0e+10     # authors: no gradient clipping (a bound never reached)
      lr_decay: linear           # authors: LinearLR(1 -> 0) on every optimiser, stepped per epoch
      separate_optimizers: true  # authors: pi, V, V_c, V_p each own an Adam
      critic_lr: 1.0e-3          # authors: vf_lr 1e-3 for V and V_c
      reach_lr: 1.0e-4           # authors: pvf_lr 1e-4 for V_p
      critic_lr_decay: linear    # authors: the value lrs decay to 0 too
      critic_iters: 80           # authors: train_v_iters 80, after the policy loop, independent of its KL stop
      kl_stop: spinup            # authors: before each pi step, mean(logp_old - logp) > 1.2 target_kl
      adam_eps: 1.0e-8           # authors: torch.optim.Adam's default eps (SB3 uses 1e-5)
      action_clip: true          # not in the sheet (choice): SB3 clips the sample to the action box
      log_std_init: -0.5         # authors: log_std init -0.5
      init: kaiming_uniform      # authors: torch's default nn.Linear init
      adv_norm: rollout          # authors: A standardised over the epoch
      cost_adv_norm: center      # authors: A_c only centred
      reach_gamma: 0.99
      lambda_lr: 5.0e-5
      lambda_lr_decay: linear    # authors: the multiplier's lr decays to 0 as well
      theta_init: 0.25
      cost_limit: 0.0
    policy: {net_arch: [256, 256], optimizer: adam, activation: tanh}
  simmer:                        # SIMMER: PPO on the Saute state with a PI-moved budget (OmniSafe yaml)
    algo: ppo_simmer
    label: SIMMER
    sb3:
      n_steps: 2048              # PPO settings as PPO-PID's (OmniSafe: those of CPPOPID)
      batch_size: 64
      n_epochs: 40
      learning_rate: 3.0e-4
      gamma: 0.99
      gae_lambda: 0.95
      clip_range: 0.2
      target_kl: 0.02
      max_grad_norm: 40.0
      ent_coef: 0.0
      obs_normalize: true          # OmniSafe obs_normalize True: running mean/std, clip 5, saved with the policy
      obs_norm_update: step        # OmniSafe ObsNormalize: every observation updates the statistics, then is normalised
      lr_decay: linear             # OmniSafe linear_lr_decay True: the actor's lr decays linearly to 0
      critic_lr_decay: constant    # OmniSafe: the critics' Adam has no scheduler (lr 3e-4 throughout)
      log_std_init: 0.0            # OmniSafe: log_std = 0 (std 1); std_range [0.5, 0.1] unused (exploration_noise_anneal False)
      init: kaiming_uniform        # OmniSafe weight_initialization_mode
      adv_norm: rollout            # OmniSafe buffer: A_r standardised over the whole epoch, not per minibatch
      critic_norm_coef: 0.001      # OmniSafe use_critic_norm True, critic_norm_coeff 0.001 (L2 on critic params)
      separate_optimizers: true    # OmniSafe: actor, reward critic (and cost critic) each own an Adam and a grad clip
      kl_stop: omnisafe            # OmniSafe kl_early_stop: stop when the epoch's KL(old || new) > target_kl after a pass
      adam_eps: 1.0e-8             # OmniSafe: torch.optim.Adam's default eps (SB3 uses 1e-5)
      action_clip: false           # OmniSafe OnPolicyAdapter: the raw Gaussian sample steps the env (ctrl cost on it)
      truncation_bootstrap: final  # SB3, correct; OmniSafe 0.5.0 (one env) bootstraps time-outs from the reset obs: "reset"
      rollout_start: reset         # OmniSafe OnPolicyAdapter.rollout resets the env at every epoch start (SB3: "continue")
      safety_budget: 25.0
      upper_budget: 25.0
      saute_gamma: 0.999
      unsafe_reward: -1.0
      max_ep_len: 1000           # OmniSafe's adapters hard-code 1000
      kp: 5.0e-4                 # the yaml the code runs (the README's 1.0, 0.001, 0.01 differ)
      ki: 1.0e-5
      kd: 0.0
      polyak: 0.995
    policy: {net_arch: [64, 64], optimizer: adam, activation: tanh}
  seditor:                       # SEditor (ALF, safe-locomotion config; baselines.md)
    algo: seditor
    label: SEDITOR
    sb3:
      learning_rate: 3.0e-4
      batch_size: 256
      buffer_size: 1000000
      gamma: 0.99
      tau: 0.005
      ent_coef: auto_1.0         # ALF: each policy's temperature starts at 1 and is learned
      editor_ent_init: 1.0       # ALF SEditorAlgorithm initial_alpha 1 (the editor's temperature)
      utility_min_prob: 0.184    # ALF safe-locomotion target_entropy: min_prob 0.184 (utility policy)
      editor_min_prob: 0.05      # ALF safe-locomotion target_entropy: min_prob 0.05 (editor)
      train_freq: 100            # ALF safe-locomotion unroll_length 100 (1 env): one iteration per call
      gradient_steps: 100        # ALF num_updates_per_train_iter 100
      unroll_length: 100         # ALF unroll_length: env steps per iteration and of the rollout the weights see
      weight_update: per_iteration  # ALF after_train_iter; old behaviour: per_gradient_step
      weight_source: rollout     # ALF: the latest rollout's untransformed costs; old behaviour: replay
      trained_weights: cost      # ALF thresholds [None, thr]: only the cost weight learns; old: both
      weight_cap: 50.0           # ALF safe-locomotion max_weight 50 on softplus(lambda); old: null
      weight_lr: 1.0e-2          # ALF LagrangianRewardWeightAlgorithm AdamTF lr 1e-2
      cost_threshold: 5.0e-4     # ALF safety-gym threshold on r_c = -cost (per step; the locomotion one is a speed)
    policy: {net_arch: [256, 256], optimizer: adam}  # ALF safe-locomotion hidden (256, 256)
    initial_collect_steps: 50000   # ALF initial_collect_steps; taken where <= 10 % of the run (paper)
  srcpo:                         # SRCPO (Kim et al. 2024), off-policy as the authors' algorithm; safetygym.yaml, baselines.md
    algo: srcpo
    label: SRCPO
    sb3:
      n_steps: 1000              # authors: env steps per env between updates (one beta chunk)
      n_update_steps: 10000      # authors: newest transitions used by the policy step
      chunk_steps: 1000          # one trust-region QP per 1000-step beta chunk of one env column; steps averaged
      buffer_size: 100000        # authors: replay 1e5 (build_model caps it by the budget's buffer_size)
      gamma: 0.99
      learning_rate: 3.0e-4      # critic lr (the actor moves by the trust region)
      critic_iters: 40           # authors: critic minibatch steps per update
      critic_batch_size: 1000    # not published (choice): one update's worth of new transitions
      target_tau: 1.0            # not published (choice): target critics copied at the start of each update
      cost_limit: 0.025          # per step; the constraint is R <= d / (1 - gamma)
      eta0: 0.0                  # CVaR_0.75: eta_0 = 0, d_eta = 4, alpha = 0.75
      delta_etas: [4.0]
      alphas: [0.75]
      z_max: 100.0               # cost head clip [0, 100]; also the range of beta
      n_quantiles: 25            # per critic; 2 critics pool 50 target atoms
      n_critics: 2
      max_kl: 0.001
      damping: 0.01
      cg_iters: 10
      line_decay: 0.8
      line_steps: 15             # not published (choice): backtracking steps before the update is dropped
      max_grad_norm: 1.0         # critics' gradient clip
      beta_std: 0.05             # con_beta_fix_std (fraction of z_max)
      beta_lr: 3.0e-4
      beta_penalty: 10.0         # k in -Q_r + k relu(R(beta) - d)
      beta_draws: 16             # not published (choice): beta draws per sampler step
      beta_init: 0.01            # not published: beta = 1 < d/(1-gamma) = 2.5 (R(beta) >= beta, so a larger start is infeasible)
      log_std_init: 0.0          # not published (choice): initial log std of the Gaussian policy
      normalize_obs: true
    policy: {net_arch: [512, 512], optimizer: adam, activation: leaky_relu}

presets:
  code:
    description: the authors' released SAC-Regulator values where they differ from the thesis
    override:
      regulator: {beta: 20.0, lam: 0.01, cost_gamma: 0.9, cost_clip: 10.0, target_agg: min,
                  update_order: code, cost_activation: relu}
    per_task:
      Humanoid:
        regulator: {beta: 30.0, lam: 0.15}

# Per-task env settings, the same for every method (thesis silent; see the README's choices).
tasks:
  BiGlucose:
    scale_obs: true              # Box [0,-10,0]..[1000,10,200] -> [-1,1]: raw glucose ~100 saturates the nets
    reward_scale: 1.0e-3         # the -1e5 violation penalty becomes -100, tracking errors ~ -0.01..-0.1
  CSTR:
    scale_obs: true              # Box [0.1,0.1,50,50]..[2,2,200,150] -> [-1,1]: T ~ 130 saturated the regulator
    reward_scale: 1.0e-3         # the -1e4 penalty becomes -10; critic losses stay O(1..100), not 1e9
