/* lmpgran: per-disk solid structure for LAMMPS, built into the bottom/reset plugin.
 *
 * Copyright (C) 2026 the lmpgran developers.
 * This program is free software; you can redistribute it and/or modify it
 * under the terms of the GNU General Public License as published by the Free
 * Software Foundation; either version 2 of the License, or (at your option)
 * any later version (GPL-2.0-or-later, compatible with LAMMPS's GPL-2).
 * It is distributed WITHOUT ANY WARRANTY; see the GNU General Public License.
 */
#ifndef LMPGRAN_COMPUTE_SOLID_ATOM_H
#define LMPGRAN_COMPUTE_SOLID_ATOM_H

#include "compute.h"

namespace LAMMPS_NS {

/* compute ID group solid/atom contact R coherence T ordered N walls XLO XHI YLO
 *
 * The solid test of lmpgran.analysis.structure for 2D disks in the pipe:
 *  - contacts: pairs of atoms with centres closer than R (every atom counts as a
 *    partner, the group only chooses the atoms computed);
 *  - coordination: contacts plus walls, a wall (planes x = XLO, x = XHI, y = YLO)
 *    counting when the atom's mirror image across it lies closer than R, i.e. its
 *    centre within R/2 of the plane;
 *  - psi_k = mean over the contacts j of exp(i k theta_ij), k = 6 and 4, theta_ij
 *    the angle of x_j - x_i to the x axis; walls are left out; 0 without contacts;
 *  - a contact is ordered when Re(psi_k(i) conj(psi_k(j))) >= T for k = 6 or 4;
 *  - an atom is solid when it has at least N ordered contacts.
 *  - clusters: solid atoms in contact (closer than R) belong to one cluster.
 * Per-atom array, 6 columns: coordination, |psi6|, |psi4|, ordered contacts,
 * solid (1 or 0), cluster label (the smallest atom ID of the atom's cluster, 0
 * for atoms that are not solid); 0 for atoms outside the group, which are neither
 * solid nor links of a cluster.  Global scalar: the number of atoms in the
 * largest cluster (0 without solid atoms).  Uses an occasional full
 * neighbour list (R must not exceed the pair cutoff plus the
 * neighbour skin) and forward
 * communication of psi_k, so that ghost atoms carry their owners' values.
 */
class ComputeSolidAtom : public Compute {
 public:
  ComputeSolidAtom(class LAMMPS *, int, char **);
  ~ComputeSolidAtom() override;
  void init() override;
  void init_list(int, class NeighList *) override;
  void compute_peratom() override;
  double compute_scalar() override;
  int pack_forward_comm(int, int *, double *, int, int *) override;
  void unpack_forward_comm(int, int, double *) override;
  double memory_usage() override;

 private:
  double contact;        // contact distance R [distance]
  double coherence;      // least Re(psi_k(i) conj(psi_k(j))) of an ordered contact
  int min_ordered;       // ordered contacts of a solid atom
  double xlo, xhi, ylo;  // wall planes [distance]
  class NeighList *list;
  int nmax;
  double **output;       // per-atom array (nmax x 5)
  double **psi;          // re psi6, im psi6, re psi4, im psi4 of owned and ghost atoms
  double *label;         // cluster label of owned and ghost atoms (0: not solid)
  enum { PSI, LABEL } comm_mode;    // what forward communication carries
};

}    // namespace LAMMPS_NS

#endif
