"""Off-screen rendering and video."""
