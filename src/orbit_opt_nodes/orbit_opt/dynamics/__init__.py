"""Symbolic dynamical systems (heyoka expressions), built once and compiled on demand."""
