"""``contactmimic play``: a trained policy live, in a browser (viser + mjviser) or MuJoCo's native
viewer, behind one session (``viewer.session``) whose methods the GUIs call."""
