"""Cognitive prior M_c: instruction -> target object, functional part, grasp types (RAG)."""
