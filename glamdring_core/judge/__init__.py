"""Verdicts on evaluated variants: feasibility (Algorithm 1 line 17), motor sets priced by the objective and
ranking by the objective (lines 18–19).
"""
