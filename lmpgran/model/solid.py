"""What counts as a solid disk: the definition shared by the deck's in-situ structure compute
and the post-hoc analysis (lmpgran.analysis.structure), so that both measure the same thing.

The numbers behind the thresholds: docs/analysis.md.  Lengths in units of d.
"""

#: contacts are pairs closer than (1 + CONTACT_TOLERANCE) d [-]
CONTACT_TOLERANCE = 0.1
#: a contact is ordered when Re(psi_k(i) psi_k(j)*) reaches this, for k = 6 or 4 [-]
COHERENCE_THRESHOLD = 0.5
#: a disk with at least this many ordered contacts is solid
MIN_ORDERED_CONTACTS = 3
#: symmetries of the bond order parameters: hexagonal and square packings
BOND_SYMMETRIES = (6, 4)
