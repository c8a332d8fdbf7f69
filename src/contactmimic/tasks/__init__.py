"""Tasks: each a scene builder, its MDP terms and config factories, with the same folder shape."""
