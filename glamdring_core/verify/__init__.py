"""Verification of a chosen design beyond its one deterministic rollout: randomised robustness, the simulated
payload margin and the cross-engine checks (a bundle's policy, and an open-loop CPG on a spec variant).
"""
