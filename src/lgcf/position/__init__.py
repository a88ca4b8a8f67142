"""Position loop (Eq. 11-34): incremental model, controller interface, PI, LQI, MPC and explicit MPC."""
