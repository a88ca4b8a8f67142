"""Plant of the inner loops (Sec. 2, Table 1): PMSM dq model, SVPWM inverter, drive train with adhesion."""
