"""The grasp task's lane: the clutter scene, its policies, the grasp episode and its demos."""
