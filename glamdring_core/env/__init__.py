"""The training environment around a backend: the controller-family contract, the observation layout, the
reward, the batched SB3 ``VecEnv`` with its fused per-step kernels, canonical gaits and the disturbances of a
randomised world.
"""
