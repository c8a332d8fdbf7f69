"""CONTACTMimic: a Unitree G1 tracks a reference motion and obeys a binary contact command."""
