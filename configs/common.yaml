# Options of the common layer (common/): the voxel grid every tour cloud goes through.
voxel_grid:
  voxel_size: 0.03   # metres; the paper's 3 cm grid

# Draco encoding of tour chunks (common/draco_codec.h).
draco_encode:
  position_bits: 11  # quantization; max error is half of (largest extent / (2^bits - 1))
  speed: 10          # 0-9 reorder points (smaller output), 10 keeps the input order

# What a decoder accepts before Draco sees the bytes.
decode_limits:
  max_points: 20000000
  max_payload_bytes: 268435456
