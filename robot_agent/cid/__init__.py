"""The Context Information Database (seed 3.3): experience store, learned (dT, dB) model, bids.

The robot-side modules (``store``, ``inference``, ``bidding``, ``trainer``) never import torch;
only ``model`` does, and ``trainer`` imports it lazily on its worker thread.
"""
