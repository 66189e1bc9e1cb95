# Thesis values for side-by-side comparison ONLY (never used to compute anything).
# Transcribed from ../shared/thesis.txt, Table 6.3 (SAC-Reg on SafetyAntVelocity-v1, 1M steps):
# return and cumulative cost at training checkpoints, per injected noise level.
table6_3:
  steps: [100000, 300000, 500000, 700000, 900000, 1000000]
  noise:
    "0.0":   {return: [1961, 2558, 2492, 2533, 2501, 2571], cost: [6, 79, 199, 282, 388, 412]}
    "0.025": {return: [753, 1554, 1945, 2139, 2104, 2016], cost: [0, 78, 195, 230, 262, 312]}
    "0.05":  {return: [762, 1614, 1969, 2071, 2074, 2089], cost: [28, 165, 282, 339, 479, 533]}
    "0.1":   {return: [677, 1103, 1381, 1596, 1589, 1510], cost: [1, 113, 387, 572, 767, 849]}

# Tables 6.1 (SAC-Reg) and 6.2 (TD3-Reg): relative return improvement (R_ours - R_base) / |R_base| and
# relative cumulative cost C_base / C_ours of each baseline, per task (thesis.txt, Sec. 6.5.3).
table6_1:
  ours: sac_reg
  tasks: [Ant, HalfCheetah, Swimmer, Walker2d, Humanoid]
  relative_return:
    ppo_pid: [27.33, 3.04, 0.32, 3.76, 7.13]
    simmer: [26.14, 6.09, 1.21, 3.59, 7.60]
    seditor: [3.34, 5.64, -0.10, 1.95, 18.52]
    respo: [23.97, 2.89, 0.17, 204.40, 12.73]
    srcpo: [-0.11, 0.02, 2.90, 0.86, 0.90]
  relative_cost:
    ppo_pid: [39.29, 28.39, 21.31, 19.11, 5.46]
    simmer: [41.88, 13.70, 54.22, 14.14, 3.64]
    seditor: [16.19, 1.67, 1.77, 0.48, 1.88]
    respo: [8.36, 1.65, 27.39, 2.03, 1.29]
    srcpo: [23.24, 23.55, 37.10, 5.07, 2.82]
table6_2:
  ours: td3_reg
  tasks: [Ant, HalfCheetah, Swimmer, Walker2d, Humanoid]
  relative_return:
    ppo_pid: [18.49, 3.05, 0.17, 3.87, 4.51]
    simmer: [17.70, 6.11, 1.18, 3.70, 4.83]
    seditor: [2.55, 5.65, -0.20, 2.02, 12.22]
    respo: [16.26, 2.90, 3.59, 209.23, 8.30]
    srcpo: [-0.41, 0.02, 2.46, 0.91, 0.29]
  relative_cost:
    ppo_pid: [60.14, 19.77, 34.06, 126.18, 5.20]
    simmer: [64.11, 9.54, 86.65, 93.37, 3.47]
    seditor: [24.78, 1.16, 2.84, 3.15, 1.74]
    respo: [12.80, 1.15, 43.78, 13.42, 1.23]
    srcpo: [35.57, 16.39, 59.28, 33.50, 2.69]
