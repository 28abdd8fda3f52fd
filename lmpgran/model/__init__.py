"""The model: parameters with units, the contact law's closed forms, the initial bed, what a solid disk is."""
