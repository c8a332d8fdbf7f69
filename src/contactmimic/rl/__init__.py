"""Learning on rsl_rl: history encoders (GLA, GRU, Transformer, flat), PICA, runs, export."""
