"""Verification of a chosen design beyond its one deterministic rollout: randomised robustness, the simulated
payload margin and the cross-engine checks (a bundle's policy, and an open-loop CPG on a spec variant); a saved
bundle re-evaluated and its contents checked whole; and the contract checks every registered plugin must pass.
"""
