"""The fetch tree's behaviours, by concept (``base``: the shared leaf; ``grasp``: the grasp subtree)."""
