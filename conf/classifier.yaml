# pakt-train-classifier +task=peg — paper table "Success-classifier architecture" and the
# classifier dataset section (about 3,000 negatives and 1,500 positives per task).
# labels=person on a real cell: pakt-train-classifier +task=peg labels=person server=tcp://HOST:PORT robot=fr3
#   cameras=realsense cameras.devices.wrist_1.serial=... operator.switches.dead_man.device=/dev/input/...
defaults:
  - robot: panda
  - cameras: link          # link: the simulator's renderer (here or on a control server) | realsense: this PC's cameras
  - operator: person       # labels=person: the dead-man switch and the success key
  - _self_
labels: simulated           # simulated: the ground-truth test labels simulated states | person: a person's success key
server: null                # tcp://HOST:PORT of a pakt-control-server (labels=person)
server_keys: null           # CURVE keys for a server bound beyond loopback: {server_public: FILE.key, client_secret: FILE.key_secret}
max_label_steps: 20000      # labels=person: give up after this many 10 Hz steps per dataset
num_positives: 1500
num_negatives: 3000
heldout_positives: 300      # separate rollouts/states (another seed) for precision and recall
heldout_negatives: 600
image_size: 128
iterations: 100
batch_size: 256
lr: 3.0e-4
threshold: 0.85             # reward = sigmoid(f(o)) > threshold
encoder_weights: null       # local .safetensors / .pt of the ResNet-10; null = random (warned)
seed: 0
