"""Control laws and their design: pure numerics (numpy/scipy), no I/O, no JSBSim, no MAVLink."""
