"""Torch side: DMP decoder, networks, datasets, augmentation, training, perception system."""
