"""Torch side: DMP decoder, networks, datasets, augmentation, training, perception system.

torchvision is imported with the package on purpose: it loads torch._dynamo and with it triton,
and that import segfaults in a process where VTK has already rendered (Drake's RenderEngineVtk).
Importing any ``rgb2dmp.learned`` module before the first render keeps a process safe.
"""

import torch  # noqa: F401
import torchvision  # noqa: F401
