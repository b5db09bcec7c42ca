"""Controller synthesis (P, deadbeat, RST), loop simulation, controller and ident nodes."""
