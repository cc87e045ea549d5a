"""Base policy stage 1: grasp interface + hand -> collision-free hand grasp candidates."""
