# Simulated SpaceMouse operator through SpaceMouseIntervention
# (pakt_env.operators.SpaceMouseOperator; device/operator parameters in SpaceMouseModel).
name: spacemouse
