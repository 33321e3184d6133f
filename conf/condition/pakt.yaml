# @package _global_
# Paper condition "pakt": controller pakt, kinesthetic interventions and demonstrations.
defaults:
  - override /controller: pakt
  - override /operator: kinesthetic
condition: pakt             # the condition's name in the run folder, summary.json and the comparison tables
