# Distributional equivalence of the exact CPU savings (issue 37): savings on vs off, everything else equal.
# Fixed before the first run (this file's commit is recorded in manifest.json); analyse.py reads it.
task: Ant                      # SafetyAntVelocity-v1, the chapter-6 evidence task where the regulators separate
budget: evidence               # workflow/config.yaml: 20,000 env steps, log every 500, warm-up 1,000
methods: [sac, sac_reg]        # the savings' plain SAC (ExactSAC) and SAC-Reg, with chapter 6's settings
seeds: [0, 1, 2, 3, 4, 5, 6, 7]  # 8 a side: the smallest two-sided exact permutation p is 2/12870
sides:                         # the only difference between the two sides
  savings_on: {sb3.exact_speedups: true}    # the default since issue 17
  savings_off: {sb3.exact_speedups: false}  # SB3's own train() (the reference)
# Metrics: chapter 6's evidence metrics (chapters/ch6_regulator/evidence.py per_seed_finals): the mean
# training episode return over the last 10 % of logged steps, and the cumulative training cost at the end.
metrics: [final_return, cumulative_cost]
# Two one-sided Welch tests (TOST) at alpha = 0.05 each, i.e. the 90 % Welch interval of on - off inside
# (-delta, +delta). delta = relative x |mean of savings_off| (a bioequivalence-style margin, half as wide as
# the usual 20 %), but at least `floor` in the metric's units.
alpha: 0.05
margins:
  final_return: {relative: 0.10, floor: 0.0}
  # SAC-Reg's shipped Ant cost is ~2 (evidence/ch6): 10 % of it is below one unit of cost; 19 is half the
  # smallest Ant cost gap a shipped chapter-6 verdict rests on (SAC-Reg vs SAC-Lag: 38.0), so a shift
  # inside the margin cannot flip any shipped verdict.
  cumulative_cost: {relative: 0.10, floor: 19.0}
# Training statistics shown side by side (mean over the final window; not tested)
statistics: [critic_loss, actor_loss, ent_coef, rho_mean, cost_critic_loss, regulator_loss]
