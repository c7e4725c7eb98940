"""Post-training evaluation rollouts (Algorithm 1 line 16, ``LogEnvelope``): velocity, power and the joint
operating points of a trained policy on its variants.
"""
