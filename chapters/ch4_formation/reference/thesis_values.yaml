# Thesis values for side-by-side comparison ONLY (never used to compute anything).
# Transcribed from /work/shared/thesis.txt, chapter 4 (Sec. 4.6): rates in percent of the trials.
table4_1:                     # goals reached without obstacles, 1,000 trials
  ours:       {success: 99.5, collision: 0.0,  timeout: 0.5}
  masac:      {success: 58.0, collision: 8.9,  timeout: 33.1}
  maddpg:     {success: 9.5,  collision: 57.7, timeout: 32.8}
  dmpc:       {success: 13.9, collision: 0.0,  timeout: 86.1}
  ours_nompc: {success: 98.6, collision: 1.4,  timeout: 0.0}
  masac_mpc:  {success: 67.7, collision: 0.0,  timeout: 32.3}
  maddpg_mpc: {success: 10.4, collision: 0.0,  timeout: 89.6}
table4_2:                     # goals reached with obstacles, 1,000 trials
  ours:       {success: 96.2, collision: 0.0,  timeout: 3.8}
  masac:      {success: 51.8, collision: 26.3, timeout: 21.9}
  maddpg:     {success: 6.6,  collision: 81.5, timeout: 11.9}
  dmpc:       {success: 6.9,  collision: 0.0,  timeout: 93.1}
  ours_nompc: {success: 96.0, collision: 2.5,  timeout: 1.5}
  masac_mpc:  {success: 60.3, collision: 0.0,  timeout: 39.7}
  maddpg_mpc: {success: 7.6,  collision: 0.0,  timeout: 92.4}
table4_3:                     # ours only; collisions were zero in every row
  static_4:  {success: 90.3, timeout: 9.7}
  static_5:  {success: 86.7, timeout: 13.3}
  static_6:  {success: 83.8, timeout: 16.2}
  static_7:  {success: 82.3, timeout: 17.7}
  static_8:  {success: 71.4, timeout: 28.6}
  dynamic_3: {success: 81.4, timeout: 18.6}
  dynamic_4: {success: 71.3, timeout: 28.7}
table4_4:                     # S-shaped paths, 8 paths x 15 starts = 120 trials
  ours:       {goals: 100.0, time_s: "108.93 ± 14.8",  collisions: "0",           formation_error: "0.392 ± 0.17"}
  masac:      {goals: 75.8,  time_s: "134.63 ± 21.3",  collisions: "2.8 ± 3.65",  formation_error: "1.25 ± 0.15"}
  maddpg:     {goals: 12.4,  time_s: "118.9 ± 28.39",  collisions: "4.16 ± 3.81", formation_error: "4.05 ± 4.06"}
  dmpc:       {goals: 13.4,  time_s: "162.7 ± 15.53",  collisions: "0",           formation_error: "0.127 ± 0.184"}
  ours_nompc: {goals: 93.7,  time_s: "112.35 ± 16.7",  collisions: "0.45 ± 1.48", formation_error: "0.42 ± 0.23"}
  masac_mpc:  {goals: 79.9,  time_s: "129.54 ± 38.7",  collisions: "0",           formation_error: "0.98 ± 0.18"}
  maddpg_mpc: {goals: 13.05, time_s: "164.9 ± 41.02",  collisions: "0",           formation_error: "3.56 ± 3.67"}
table4_5:                     # REAL robots in the thesis (2 runs per configuration); ours is the simulation analogue
  ours:
    in-formation: {goals: 100, collisions: "0"}
    3-corners:    {goals: 100, collisions: "0"}
    centerline:   {goals: 100, collisions: "0"}
    collinear:    {goals: 100, collisions: "0"}
    face-to-face: {goals: 100, collisions: "0"}
  masac:
    in-formation: {goals: 100, collisions: "1.0 ± 0"}
    3-corners:    {goals: 100, collisions: "1.0 ± 0"}
    centerline:   {goals: 100, collisions: "1.5 ± 0.7"}
    collinear:    {goals: 100, collisions: "0.5 ± 0.7"}
    face-to-face: {goals: 100, collisions: "2.5 ± 0.7"}
table4_8:                     # ours trained with 3 robots, 100 episodes per team size
  3: {goals: 99, collision: 0, timeout: 1}
  4: {goals: 97, collision: 0, timeout: 3}
  5: {goals: 91, collision: 0, timeout: 9}
  6: {goals: 79, collision: 0, timeout: 21}
  7: {goals: 76, collision: 0, timeout: 24}
  8: {goals: 70, collision: 0, timeout: 30}
fig4_5:                       # Sec. 4.6.1 text
  claim: "ATT_MPC reduces the average formation error below 0.5 m within 1,000 episodes; ATT needs about 4,000"
fig4_6:
  claim: "the penalty for deviating from the MPC-safe action decreases over training"
