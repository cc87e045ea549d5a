"""Temporal prior M_t: track a target over frames and move its grasps with it."""
