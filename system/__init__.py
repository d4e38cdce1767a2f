"""DMP math, image-to-plane projection and the Drake systems built on them (no torch)."""
