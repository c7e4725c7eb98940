"""Physics: the simulator backend contract with the engine-independent batched machinery every backend shares
(:mod:`.backend`) and the ground the robots walk on (:mod:`.terrain`).
"""
