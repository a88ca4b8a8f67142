"""Vector control of the PMSMs (Fig. 3, Eq. 7): transforms, current and speed PI loops, field weakening, tuning."""
