# The paper's results table (Tab. "Results on the four tasks"): one trained operator on real
# robots; RAM is the mean over five seeds, the other rows are single runs. pakt-experiment prints
# our simulated figures beside these; they are reference data, never a target for tuning.
peg:
  initial_demo_time_s: {baseline: 216, hybrid: 199, pakt: 183}
  success_rate: {baseline: 1.0, hybrid: 1.0, pakt: 1.0}
  cycle_time_s: {baseline: 3.88, hybrid: 2.25, pakt: 2.17}
  cumulative_interventions: {baseline: 6276, hybrid: 2690, pakt: 980}
ram:
  initial_demo_time_s: {baseline: 243, hybrid: 219, pakt: 182}
  success_rate: {baseline: 0.88, hybrid: 0.99, pakt: 0.98}
  cycle_time_s: {baseline: 5.2, hybrid: 4.07, pakt: 4.0}
  cumulative_interventions: {baseline: 8780, hybrid: 5205, pakt: 3325}
limit_fixture:
  initial_demo_time_s: {baseline: 209, hybrid: 194, pakt: 177}
  success_rate: {baseline: 0.99, hybrid: 0.98, pakt: 0.99}
  cycle_time_s: {baseline: 3.01, hybrid: 1.87, pakt: 1.92}
  cumulative_interventions: {baseline: 5937, hybrid: 2026, pakt: 1342}
busbar:
  initial_demo_time_s: {baseline: 221, hybrid: 187, pakt: 146}
  success_rate: {baseline: 0.85, hybrid: 0.98, pakt: 0.99}
  cycle_time_s: {baseline: 3.91, hybrid: 2.09, pakt: 2.03}
  cumulative_interventions: {baseline: 9286, hybrid: 2920, pakt: 1327}
