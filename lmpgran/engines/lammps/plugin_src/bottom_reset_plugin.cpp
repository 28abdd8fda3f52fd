/* lmpgran: registration of fix bottom/reset and compute solid/atom with the LAMMPS
 * plugin loader.
 *
 * Copyright (C) 2026 the lmpgran developers.  GPL-2.0-or-later, like LAMMPS;
 * see fix_bottom_reset.h for the notice.  One library, two styles.
 *
 * The PyPI LAMMPS wheel ships no lammpsplugin.h and no version.h, so the
 * registration record is declared here with the layout the loader expects
 * (LAMMPS "Developer_plugins" documentation), and the version string is
 * passed in by the build as LMPGRAN_LAMMPS_VERSION.
 */
#include "compute_solid_atom.h"
#include "fix_bottom_reset.h"

using namespace LAMMPS_NS;

extern "C" {
typedef void *(lammpsplugin_factory1)(void *);
typedef void *(lammpsplugin_factory2)(void *, int, char **);
typedef struct {
  const char *version;
  const char *style;
  const char *name;
  const char *info;
  const char *author;
  union {
    lammpsplugin_factory1 *v1;
    lammpsplugin_factory2 *v2;
  } creator;
  void *handle;
} lammpsplugin_t;
typedef void (*lammpsplugin_regfunc)(lammpsplugin_t *, void *);
void lammpsplugin_init(void *, void *, void *);
}

#ifndef LMPGRAN_LAMMPS_VERSION
#error "define LMPGRAN_LAMMPS_VERSION to the LAMMPS version string, e.g. \"22 Jul 2025\""
#endif

static Compute *create_compute_solid_atom(LAMMPS *lmp, int narg, char **arg)
{
  return new ComputeSolidAtom(lmp, narg, arg);
}

static Fix *create_fix_bottom_reset(LAMMPS *lmp, int narg, char **arg)
{
  return new FixBottomReset(lmp, narg, arg);
}

extern "C" void lammpsplugin_init(void *lmp, void *handle, void *regfunc)
{
  lammpsplugin_t plugin;
  plugin.version = LMPGRAN_LAMMPS_VERSION;
  plugin.style = "fix";
  plugin.name = "bottom/reset";
  plugin.info = "lmpgran velocity-reset bottom wall (Awazu pipe model)";
  plugin.author = "lmpgran developers";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_fix_bottom_reset;
  plugin.handle = handle;
  ((lammpsplugin_regfunc) regfunc)(&plugin, lmp);

  plugin.style = "compute";
  plugin.name = "solid/atom";
  plugin.info = "lmpgran per-disk solid structure: contacts with walls, psi6/psi4, coherent order";
  plugin.creator.v2 = (lammpsplugin_factory2 *) &create_compute_solid_atom;
  ((lammpsplugin_regfunc) regfunc)(&plugin, lmp);
}
