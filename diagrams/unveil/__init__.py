"""The unveil task's lane: the vine scene, its policies, demonstrator, episode and demos."""
