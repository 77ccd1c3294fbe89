# The shipped 3D-SMNet matcher's sizes, read by `smnet-train matcher --kind smnet --config` over the
# paper's settings (server/match/learned_matchers.h). The attention MLP over the 2 m n pairs [h_i; h_j] is
# 512 -> 64 -> 32 -> 1 where the paper has 512 -> 256 -> 64 -> 1: its 256 x 64 layer was most of the
# matching time (40 x 40 objects: 1.0 ms -> 0.42 ms on one core, ./build/bin/matcher_bench), and the
# smaller one gives the same change accuracy (models/matchers.md). The dustbin MLP keeps the paper's sizes.
# The seed is the one of three (2024-2026) that scored best on the fresh val episodes through the server.
matcher:
  kind: smnet
  net: {attention_mlp: [64, 32, 1]}
  seed: 2025
