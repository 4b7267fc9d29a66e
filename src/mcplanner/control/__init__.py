"""Closed-loop execution of generated plans and the replanning schedule."""
