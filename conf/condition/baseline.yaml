# @package _global_
# Paper condition "baseline": controller c5, spacemouse interventions and demonstrations.
defaults:
  - override /controller: c5
  - override /operator: spacemouse
condition: baseline         # the condition's name in the run folder, summary.json and the comparison tables
