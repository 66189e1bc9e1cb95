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
