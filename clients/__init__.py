"""Clients of the planning service (HTTP, zenoh, PR2 executor); they never import torch."""
