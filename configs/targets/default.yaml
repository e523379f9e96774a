# World targets (paper Sec. 4.2): flow3d, dino, pixel; encoder pretraining.
targets:
  cache_version: 1
  flow3d:
    num_queries: 256      # M query points per timestep
    seed: 0
    points: all           # all | scene: never query the agent's own arm, gripper or hand (tracks/part)
  dino:
    weights: ""           # HF-named DINOv2 safetensors (egowam pretrain-dino writes one)
    heads: 6              # used when the file's metadata lacks num_attention_heads
    image_size: [56, 56]  # H, W fed to the ViT (multiples of the patch size)
  pixel:
    weights: ""           # pixel VAE safetensors from egowam pretrain-vae, or a TAEHV file
    encoder: vae          # vae | taehv
    image_size: [64, 64]
  pretrain_vae:
    base_channels: 32
    latent_channels: 8
    image_size: 64
    steps: 300
    batch: 16
    lr: 1.0e-3
    kl_weight: 1.0e-3
    max_frames: 2000
    frame_stride: 1
    seed: 0
  pretrain_dino:
    dim: 96
    depth: 4
    heads: 4
    mlp_dim: 192
    patch: 8
    registers: 0
    head_hidden: 256
    head_bottleneck: 64
    out_dim: 512
    global_size: 64
    local_size: 32
    local_crops: 4
    global_scale: [0.4, 1.0]
    local_scale: [0.1, 0.4]
    student_temp: 0.1
    teacher_temp: 0.04
    center_momentum: 0.9
    ema: 0.99
    steps: 300
    batch: 16
    lr: 5.0e-4
    weight_decay: 0.04
    max_frames: 2000
    frame_stride: 1
    seed: 0
