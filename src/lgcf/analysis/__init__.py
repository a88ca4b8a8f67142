"""Analysis: tracking error, error impact factors (Eq. 35-42), constraint checks, figures."""
