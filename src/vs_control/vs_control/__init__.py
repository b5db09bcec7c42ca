"""Controller synthesis (P, deadbeat, RST, thresholded integrator), loop simulation, controller and identification nodes."""
