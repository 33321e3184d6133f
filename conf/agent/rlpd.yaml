# RLPD agent: paper tables "Shared policy and training details" and "Actor, critic, and
# optimization details" and the paper's losses; HIL-SERL's choices only where the paper is silent (switchable).
hidden: [256, 256]          # hidden layers of actor and critics (LayerNorm + tanh)
n_critics: 2                # critic ensemble size (clipped double Q: min over the target critics)
gamma: 0.97                 # discount per 10 Hz step
tau: 0.005                 # Polyak averaging
lr: 3.0e-4                 # all networks
init_temperature: 1.0e-2    # initial entropy temperature alpha (auto-tuned to target_entropy)
target_entropy: null       # null: -|A| / 2
std_min: 1.0e-5             # lower bound of the actor's Gaussian std (before tanh)
std_max: 5.0                # upper bound of the actor's Gaussian std (before tanh)
critic_actor_ratio: 2       # critic updates per actor update
entropy_backup: true       # the paper's L_Q: min_i Qbar_i(o', a') - alpha log pi(a'|o'); false = HIL-SERL (no entropy term)
actor_critic_reduction: mean  # over critics in the actor loss; the paper is silent: HIL-SERL's mean ("min" = SAC)
reward_bias: 0.0            # added to every stored reward before the critic target
# Pixels: paper table "Vision encoder and data augmentation details".
image_features: auto       # raw: uint8 images in the buffers, random crop + frozen ResNet-10 per batch (paper);
                           # cached: frozen-encoder maps stored once (float16), no augmentation;
                           # auto: raw on a GPU, cached on the CPU (the run logs which it chose)
encoder_weights: null      # local ResNet-10 weights (.safetensors / .pt, see pakt-convert-resnet10); null = random
num_spatial_blocks: 8       # spatial learned embeddings per camera (keypoint-like features of the 4 x 4 maps)
bottleneck: 256             # width of the layer after each camera's spatial embeddings
proprio_dim: 64            # tcp_pose/tcp_vel through their own Linear + LayerNorm + tanh (HIL-SERL)
crop_padding: 4             # random-crop augmentation: pad by this many pixels, crop back to image_size
cached_crops: 1            # cached only: maps stored per frame; K > 1: the frame and K - 1 random crops, one drawn
                           # per sample in every update (the paper's augmentation at K x the storage and encoding)
