"""The controller unit: the position-loop software of the facility as one step (:mod:`.unit`), its vision
intake (:mod:`.intake`), its command limiter (:mod:`.limiter`) and its packet log (:mod:`.packets`)."""
