/* lmpgran: per-disk solid structure for LAMMPS, built into the bottom/reset plugin.
 *
 * Copyright (C) 2026 the lmpgran developers.
 * This program is free software; you can redistribute it and/or modify it
 * under the terms of the GNU General Public License as published by the Free
 * Software Foundation; either version 2 of the License, or (at your option)
 * any later version (GPL-2.0-or-later, compatible with LAMMPS's GPL-2).
 * It is distributed WITHOUT ANY WARRANTY; see the GNU General Public License.
 */
#include "compute_solid_atom.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "force.h"
#include "memory.h"
#include "neigh_list.h"
#include "neighbor.h"
#include "pair.h"
#include "update.h"
#include "utils.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mpi.h>
#include <vector>

using namespace LAMMPS_NS;

ComputeSolidAtom::ComputeSolidAtom(LAMMPS *lmp, int narg, char **arg) :
    Compute(lmp, narg, arg), contact(0.0), coherence(0.0), min_ordered(0), xlo(0.0), xhi(0.0),
    ylo(0.0), list(nullptr), nmax(0), output(nullptr), psi(nullptr), label(nullptr), comm_mode(PSI)
{
  if (narg != 13 || strcmp(arg[3], "contact") != 0 || strcmp(arg[5], "coherence") != 0 ||
      strcmp(arg[7], "ordered") != 0 || strcmp(arg[9], "walls") != 0)
    error->all(FLERR, "Illegal compute solid/atom command: expected 'compute ID group solid/atom "
                      "contact R coherence T ordered N walls XLO XHI YLO'");
  contact = utils::numeric(FLERR, arg[4], false, lmp);
  coherence = utils::numeric(FLERR, arg[6], false, lmp);
  min_ordered = utils::inumeric(FLERR, arg[8], false, lmp);
  xlo = utils::numeric(FLERR, arg[10], false, lmp);
  xhi = utils::numeric(FLERR, arg[11], false, lmp);
  ylo = utils::numeric(FLERR, arg[12], false, lmp);
  if (!(contact > 0.0)) error->all(FLERR, "Compute solid/atom: contact must be > 0, got {}", contact);
  if (!(coherence > 0.0 && coherence <= 1.0))
    error->all(FLERR, "Compute solid/atom: coherence must be in (0, 1], got {}", coherence);
  if (min_ordered < 1) error->all(FLERR, "Compute solid/atom: ordered must be >= 1, got {}", min_ordered);
  if (!(xlo < xhi)) error->all(FLERR, "Compute solid/atom: walls need XLO < XHI, got {} {}", xlo, xhi);

  scalar_flag = 1;
  extscalar = 0;
  peratom_flag = 1;
  size_peratom_cols = 6;
  comm_forward = 4;
}

ComputeSolidAtom::~ComputeSolidAtom()
{
  memory->destroy(output);
  memory->destroy(psi);
  memory->destroy(label);
}

void ComputeSolidAtom::init()
{
  if (domain->dimension != 2) error->all(FLERR, "Compute solid/atom needs a 2D system (dimension 2)");
  // the neighbour lists hold the pairs within the pair cutoff plus the skin
  if (force->pair == nullptr) error->all(FLERR, "Compute solid/atom needs a pair style (for its neighbour list)");
  const double reach = force->pair->cutforce + neighbor->skin;
  if (contact > reach)
    error->all(FLERR, "Compute solid/atom: contact {} is beyond the neighbour cutoff {} (pair cutoff + skin)",
               contact, reach);
  neighbor->add_request(this, NeighConst::REQ_FULL | NeighConst::REQ_OCCASIONAL);
}

void ComputeSolidAtom::init_list(int /*id*/, NeighList *ptr)
{
  list = ptr;
}

/* psi_k of the owned atoms; psi_k to the ghosts; ordered contacts and the solid
 * flag; then the clusters, as compute cluster/atom labels them: every solid atom
 * starts with its own ID and takes the smallest label among its solid contacts,
 * labels going to the ghosts between sweeps, until no label changes on any rank. */
void ComputeSolidAtom::compute_peratom()
{
  invoked_peratom = update->ntimestep;

  if (atom->nmax > nmax) {
    memory->destroy(output);
    memory->destroy(psi);
    memory->destroy(label);
    nmax = atom->nmax;
    memory->create(output, nmax, size_peratom_cols, "solid/atom:output");
    memory->create(psi, nmax, 4, "solid/atom:psi");
    memory->create(label, nmax, "solid/atom:label");
    array_atom = output;
  }

  neighbor->build_one(list);

  double **x = atom->x;
  const int *mask = atom->mask;
  const int nlocal = atom->nlocal;
  const double contactsq = contact * contact;
  const double half = 0.5 * contact;
  const int inum = list->inum;
  const int *ilist = list->ilist;
  const int *numneigh = list->numneigh;
  int **firstneigh = list->firstneigh;

  for (int i = 0; i < nlocal; i++) {
    for (int c = 0; c < size_peratom_cols; c++) output[i][c] = 0.0;
    for (int c = 0; c < 4; c++) psi[i][c] = 0.0;
  }

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    if (!(mask[i] & groupbit)) continue;
    int contacts = 0;
    double re6 = 0.0, im6 = 0.0, re4 = 0.0, im4 = 0.0;
    for (int jj = 0; jj < numneigh[i]; jj++) {
      const int j = firstneigh[i][jj] & NEIGHMASK;
      const double dx = x[j][0] - x[i][0];
      const double dy = x[j][1] - x[i][1];
      if (dx * dx + dy * dy >= contactsq) continue;
      const double theta = atan2(dy, dx);
      re6 += cos(6.0 * theta);
      im6 += sin(6.0 * theta);
      re4 += cos(4.0 * theta);
      im4 += sin(4.0 * theta);
      contacts++;
    }
    if (contacts > 0) {
      psi[i][0] = re6 / contacts;
      psi[i][1] = im6 / contacts;
      psi[i][2] = re4 / contacts;
      psi[i][3] = im4 / contacts;
    }
    const int walls = (xhi - x[i][0] < half) + (x[i][0] - xlo < half) + (x[i][1] - ylo < half);
    output[i][0] = contacts + walls;
    output[i][1] = sqrt(psi[i][0] * psi[i][0] + psi[i][1] * psi[i][1]);
    output[i][2] = sqrt(psi[i][2] * psi[i][2] + psi[i][3] * psi[i][3]);
  }

  comm_mode = PSI;
  comm->forward_comm(this, 4);

  for (int ii = 0; ii < inum; ii++) {
    const int i = ilist[ii];
    if (!(mask[i] & groupbit)) continue;
    int ordered = 0;
    for (int jj = 0; jj < numneigh[i]; jj++) {
      const int j = firstneigh[i][jj] & NEIGHMASK;
      const double dx = x[j][0] - x[i][0];
      const double dy = x[j][1] - x[i][1];
      if (dx * dx + dy * dy >= contactsq) continue;
      const double coherent6 = psi[i][0] * psi[j][0] + psi[i][1] * psi[j][1];
      const double coherent4 = psi[i][2] * psi[j][2] + psi[i][3] * psi[j][3];
      if (coherent6 >= coherence || coherent4 >= coherence) ordered++;
    }
    output[i][3] = ordered;
    output[i][4] = (ordered >= min_ordered) ? 1.0 : 0.0;
  }

  const tagint *tag = atom->tag;
  for (int i = 0; i < nlocal; i++) label[i] = (output[i][4] > 0.0) ? (double) tag[i] : 0.0;
  comm_mode = LABEL;
  while (true) {
    comm->forward_comm(this, 1);
    int changed = 0;
    bool sweep = true;
    while (sweep) {
      sweep = false;
      for (int ii = 0; ii < inum; ii++) {
        const int i = ilist[ii];
        if (label[i] == 0.0) continue;
        for (int jj = 0; jj < numneigh[i]; jj++) {
          const int j = firstneigh[i][jj] & NEIGHMASK;
          if (label[j] == 0.0 || label[j] >= label[i]) continue;
          const double dx = x[j][0] - x[i][0];
          const double dy = x[j][1] - x[i][1];
          if (dx * dx + dy * dy >= contactsq) continue;
          label[i] = label[j];
          sweep = true;
          changed = 1;
        }
      }
    }
    int anywhere = 0;
    MPI_Allreduce(&changed, &anywhere, 1, MPI_INT, MPI_MAX, world);
    if (!anywhere) break;
  }
  for (int i = 0; i < nlocal; i++) output[i][5] = label[i];
}

/* Disks in the largest cluster: the labels of the solid atoms of every rank,
 * gathered on every rank, sorted, and the longest run of one label counted. */
double ComputeSolidAtom::compute_scalar()
{
  invoked_scalar = update->ntimestep;
  if (invoked_peratom != update->ntimestep) compute_peratom();

  std::vector<double> mine;
  for (int i = 0; i < atom->nlocal; i++)
    if (label[i] > 0.0) mine.push_back(label[i]);
  const int count = static_cast<int>(mine.size());
  std::vector<int> counts(comm->nprocs), displs(comm->nprocs, 0);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, world);
  for (int p = 1; p < comm->nprocs; p++) displs[p] = displs[p - 1] + counts[p - 1];
  std::vector<double> all(displs.back() + counts.back());
  MPI_Allgatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), displs.data(), MPI_DOUBLE,
                 world);
  std::sort(all.begin(), all.end());
  std::size_t largest = 0;
  for (std::size_t start = 0, end = 0; start < all.size(); start = end) {
    while (end < all.size() && all[end] == all[start]) end++;
    largest = std::max(largest, end - start);
  }
  scalar = static_cast<double>(largest);
  return scalar;
}

int ComputeSolidAtom::pack_forward_comm(int n, int *list_, double *buf, int /*pbc_flag*/, int * /*pbc*/)
{
  int m = 0;
  for (int k = 0; k < n; k++) {
    const int j = list_[k];
    if (comm_mode == PSI)
      for (int c = 0; c < 4; c++) buf[m++] = psi[j][c];
    else
      buf[m++] = label[j];
  }
  return m;
}

void ComputeSolidAtom::unpack_forward_comm(int n, int first, double *buf)
{
  int m = 0;
  for (int i = first; i < first + n; i++) {
    if (comm_mode == PSI)
      for (int c = 0; c < 4; c++) psi[i][c] = buf[m++];
    else
      label[i] = buf[m++];
  }
}

double ComputeSolidAtom::memory_usage()
{
  return (double) nmax * (size_peratom_cols + 5) * sizeof(double);
}
