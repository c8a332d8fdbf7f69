"""The Unitree G1 (29 DoF): the robot built from its facts table (``robot``), its 12 logical contact
bodies (``bodies``) and the sites that motion authoring and retargeting track (``sites``)."""
