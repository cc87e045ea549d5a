"""Base policy stage 2: hand-agnostic stability scorer over HOI representations."""
