"""PettingZoo environments: the generative process (the true world) agents act in."""
