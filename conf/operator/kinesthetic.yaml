# Simulated kinesthetic operator through GuideMode (pakt_env.operators.KinestheticOperator;
# hand-model parameters and their sources in HandModel's docstring).
name: kinesthetic
