"""3D view of the stand and the quarter car (viser): recorded replays and the live rig."""
