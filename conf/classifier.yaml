# pakt-train-classifier +task=peg — paper table "Success-classifier architecture" and the
# classifier dataset section (about 3,000 negatives and 1,500 positives per task).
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
