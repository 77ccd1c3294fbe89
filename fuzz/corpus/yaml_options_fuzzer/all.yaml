decode: {max_points: 1000, max_payload_bytes: 100000}
encode: {position_bits: 11, speed: 10}
chunking:
  max_points_per_chunk: 500
  encode: {position_bits: 12}
voxel_grid: {voxel_size: 0.03}
