# @package _global_
# Paper condition "hybrid": controller pakt, spacemouse interventions and demonstrations.
defaults:
  - override /controller: pakt
  - override /operator: spacemouse
condition: hybrid           # the condition's name in the run folder, summary.json and the comparison tables
