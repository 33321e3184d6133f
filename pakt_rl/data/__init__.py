"""Data in and out of training: demonstrations (:mod:`~pakt_rl.data.demos`, recorded by a
simulated operator or a person) in the safetensors file format (:mod:`~pakt_rl.data.demo_file`,
no torch needed), their export to LeRobot datasets, and the conversion of HIL-SERL's
ResNet-10 weights. Importing this package imports nothing else."""
