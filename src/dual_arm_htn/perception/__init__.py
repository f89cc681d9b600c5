"""Perception: colour segmentation of the ceiling view, XOR shape similarity, and the belief (S, P)."""
