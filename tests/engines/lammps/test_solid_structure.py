"""The in-situ solid structure (the plugin's compute solid/atom) against structure.py and LAMMPS's hexorder/atom.

One short run of a bed that holds solid: a = 9 d, b = 20 d, eta = 3, g = 0.006, 150 tau.  The
square lattice it starts from is solid (176 of 180 disks: all but the 4 corners), melts within
~50 tau, and a solid cluster grows again (solid fraction ~0.1-0.2 by 150 tau; measured), so
its frames cover a solid, a melting and a recrystallising bed.
"""

import numpy as np
import pytest

from lmpgran.analysis.flat_region import analyse_snapshots, insitu_structure
from lmpgran.analysis.structure import frame_structure
from lmpgran.engines.lammps import deck, lammps_env
from lmpgran.io import dumps, insitu
from lmpgran.lifecycle import runner
from lmpgran.model.bed import Bed, write_data_file
from lmpgran.model.params import SimulationParams

pytestmark = pytest.mark.lammps        # starts LAMMPS or builds its plugin

_BASE = SimulationParams(width=9.0, bed_height=20.0, eta=3.0, gravity=0.006, run_time=300.0, sample_interval=0.5,
                         structure_interval=1.0, restart_interval=1000.0)
#: frames dumped on the steps of the structure samples
SOLID = _BASE.replace(dump_interval=_BASE.structure_every * _BASE.time_step)
#: per-disk outputs of compute solid/atom, at full precision, on the dump's steps
PER_DISK = ("dump per_disk all custom ${structure_every} per_disk.dump id x y c_solid[1] c_solid[2] c_solid[3] "
            "c_solid[4] c_solid[5] c_solid[6]\ndump_modify per_disk sort id format float %.17g")




def read_per_disk(path):
    """(steps, frames[f, disk, (id x y coordination psi6 psi4 ordered solid label)]) of the per-disk dump."""
    lines = path.read_text().splitlines()
    steps, frames, i = [], [], 0
    while i < len(lines):
        steps.append(int(lines[i + 1]))
        n = int(lines[i + 3])
        frames.append(np.loadtxt(lines[i + 9:i + 9 + n], ndmin=2))
        i += 9 + n
    return np.array(steps), np.array(frames)


@pytest.fixture(scope="module")
def solid_run(tmp_path_factory, plugin_file):
    """The run of SOLID by its deck in this process, with the per-disk dump beside it: (directory, steps, frames)."""
    directory = tmp_path_factory.mktemp("solid")
    deck_file = deck.write_deck_files(directory, SOLID, plugin_file)
    setup = deck.split_run_command(deck_file.read_text())
    with lammps_env.working_directory(directory):
        lmp = lammps_env.open_lammps()
        lammps_env.command(lmp, setup + PER_DISK)
        lammps_env.command(lmp, "run ${n_steps}")
        lmp.close()
    steps, frames = read_per_disk(directory / "per_disk.dump")
    return directory, steps, frames


def test_per_disk_structure_matches_structure_py(solid_run):
    directory, steps, frames = solid_run
    assert len(steps) == SOLID.n_steps // SOLID.structure_every + 1
    flips, solid_total = 0, 0
    for frame in frames:
        post = frame_structure(frame[:, 1:3], SOLID.width, area_fraction=False)
        np.testing.assert_array_equal(frame[:, 3], post.coordination)       # integer contacts: exact
        # freud's Hexatic works in float32 (positions, angles, sums): measured differences up to 1.2e-4
        # for disks at y ~ 28 d, growing with y as the float32 spacing does; the plugin is float64
        np.testing.assert_allclose(frame[:, 4], post.psi6, atol=5e-4)
        np.testing.assert_allclose(frame[:, 5], post.psi4, atol=5e-4)
        flips += int(np.count_nonzero((frame[:, 7] > 0) != post.solid))
        solid_total += int(post.solid.sum())
        labels = frame[:, 8]
        assert np.all((labels > 0) == (frame[:, 7] > 0))
        sizes = np.unique(labels[labels > 0], return_counts=True)[1]
        if flips == 0:
            assert (sizes.max() if len(sizes) else 0) == post.largest_cluster
            # the same partition: each plugin label is one structure.py cluster
            for label in np.unique(labels[labels > 0]):
                assert len(np.unique(post.cluster[labels == label])) == 1
    # float-edge cases only: a coherence Re(psi_i psi_j*) within float32 rounding of 0.5 (none seen)
    assert solid_total > 5000 and flips <= 2, (flips, solid_total)


def test_structure_files_hold_the_per_disk_sums(solid_run):
    """structure.dat and solid_profile.dat are the sums of the per-disk flags of the same steps."""
    directory, steps, frames = solid_run
    structure = insitu.read_structure(directory / "structure.dat")
    np.testing.assert_array_equal(structure["step"], steps)
    np.testing.assert_array_equal(structure["n_solid"], frames[:, :, 7].sum(axis=1))
    np.testing.assert_allclose(structure["mean_psi6"], frames[:, :, 4].mean(axis=1), rtol=1e-10)
    largest = [max(np.unique(f[f[:, 8] > 0, 8], return_counts=True)[1], default=0) for f in frames]
    np.testing.assert_array_equal(structure["largest_cluster"], largest)
    profile = insitu.read_solid_profile(directory / "solid_profile.dat")
    for step, frame in zip(steps[::25], frames[::25]):
        rows = profile[profile["step"] == step]
        row_of = np.floor(frame[:, 2] / SOLID.diameter).astype(int)
        expected = np.bincount(row_of, weights=frame[:, 7])[row_of.min():]
        np.testing.assert_array_equal(rows["solid"], expected[np.bincount(row_of)[row_of.min():] > 0])
        assert rows["count"].sum() == SOLID.n_disks


def test_insitu_summary_matches_post_hoc_on_the_runs_dump(solid_run):
    """flat_region from structure.dat + solid_profile.dat against structure.py on dump.lammpstrj (%.10g).

    Solid fraction and largest cluster: the per-disk flags agree (previous test), and the dump's
    10 significant digits move a centre by <= 5e-10 d, which flips a contact or a coherence only
    within ~1e-9 of its threshold, so the means agree to the flags that differ: at most 2 in the
    run's 300 x 180 disk-frames.  h: the in-situ phi(u) is taken over the d x d row holding
    u + y_CM, the post-hoc one over [u - d/2, u + d/2): each edge of a block moves by at most
    d/2, so |h_insitu - h_posthoc| <= d.  The first 10 samples (the initial lattice melting)
    have a flat region (h ~ 2-10 d), the whole run none.
    """
    directory, _, _ = solid_run
    series = insitu.read_series(directory / "series.dat", SOLID.time_step)
    structure = insitu.read_structure(directory / "structure.dat")
    profile = insitu.read_solid_profile(directory / "solid_profile.dat")
    for last in (5, 10, None):
        chosen = structure if last is None else structure[structure["step"] <= last * SOLID.structure_every]
        stop = chosen["step"].iloc[-1]
        ours = insitu_structure(chosen, profile, series, SOLID.width, n_disks=SOLID.n_disks)
        theirs = analyse_snapshots([f for f in dumps.iter_frames(directory / "dump.lammpstrj") if f.step <= stop],
                                   SOLID.width)
        assert len(ours.solid_fraction) == len(theirs.solid_fraction)
        assert ours.solid_fraction_mean == pytest.approx(theirs.solid_fraction_mean,
                                                         abs=2 / (SOLID.n_disks * len(chosen)))
        assert abs(ours.largest_cluster.mean() - theirs.largest_cluster.mean()) <= 2 / len(chosen)
        assert abs(ours.h - theirs.h) <= SOLID.diameter
        np.testing.assert_allclose(ours.y_cm, theirs.y_cm, atol=1e-8)
        if last is not None:
            assert theirs.h > 2.0                      # a flat region to compare
    assert 0.05 < ours.solid_fraction_mean < 0.5       # solid and fluid both present in the run


def test_psi6_matches_lammps_hexorder(solid_run, plugin_file, tmp_path):
    """|psi6| of compute solid/atom against LAMMPS's own compute hexorder/atom on frames of the run.

    An independent code: hexorder/atom with cutoff 1.1 d and nnn = n averages over the n nearest
    neighbours within the cutoff, so for a disk with exactly n contacts (coord/atom, cutoff 1.1 d)
    it is our psi6.  ``nnn NULL`` (all neighbours within the cutoff) is no use: this LAMMPS divides
    its sum by nnn = 0 (inf, seen on the 22 Jul 2025 wheel).  pair zero gives the neighbour lists
    a 1.3 d cutoff without forces (gran/hooke's pair cutoff is d, below which hexorder refuses 1.1).
    """
    from lammps import LMP_STYLE_ATOM, LMP_TYPE_ARRAY, LMP_TYPE_VECTOR

    _, _, frames = solid_run
    most = 6
    compared = np.zeros(most + 1, dtype=int)
    for frame in frames[::30]:
        write_data_file(Bed(positions=frame[:, 1:3], velocities=np.zeros((len(frame), 2))), SOLID,
                        tmp_path / "frame.data")
        script = [f"units lj\ndimension 2\natom_style sphere\nboundary f fm p\nread_data {tmp_path / 'frame.data'}",
                  "pair_style zero 1.3\npair_coeff * *", f"plugin load {plugin_file}",
                  "compute solid all solid/atom contact 1.1 coherence 0.5 ordered 3 walls -4.5 4.5 0.0",
                  "compute contacts all coord/atom cutoff 1.1"]
        script += [f"compute hex{n} all hexorder/atom degree 6 nnn {n} cutoff 1.1" for n in range(1, most + 1)]
        lmp = lammps_env.open_lammps()
        try:
            lammps_env.command(lmp, "\n".join(script) + "\nrun 0")
            order = np.argsort(np.array(lmp.numpy.extract_atom("id")))
            ours = np.array(lmp.numpy.extract_compute("solid", LMP_STYLE_ATOM, LMP_TYPE_ARRAY))[order]
            contacts = np.array(lmp.numpy.extract_compute("contacts", LMP_STYLE_ATOM, LMP_TYPE_VECTOR))[order]
            for n in range(1, most + 1):
                q = np.array(lmp.numpy.extract_compute(f"hex{n}", LMP_STYLE_ATOM, LMP_TYPE_ARRAY))[order]
                chosen = contacts == n
                np.testing.assert_allclose(ours[chosen, 1], np.hypot(q[chosen, 0], q[chosen, 1]), atol=1e-12)
                compared[n] += int(chosen.sum())
        finally:
            lmp.close()
    assert compared[1:5].min() > 10 and compared.sum() > 500, compared     # disks of each common coordination


def test_resumed_run_appends_the_structure_and_analyze_uses_it(tmp_path, monkeypatch):
    """A run interrupted after its first restart resumes through in.resume.lammps: structure.dat and
    solid_profile.dat hold every sample once, in order; lmpgran analyze takes the solid structure
    from them (no dump) and reports their mean."""
    params = SOLID.replace(run_time=60.0, dump_interval=0.0, restart_interval=20.0)
    real_call = runner._Progress.__call__

    def interrupt_late(self, step):
        real_call(self, step)
        if step >= params.steps(30.0) and not (tmp_path / "resumed").exists():
            raise KeyboardInterrupt

    monkeypatch.setattr(runner._Progress, "__call__", interrupt_late)
    with pytest.raises(KeyboardInterrupt):
        runner.run(params, tmp_path, progress=False)
    (tmp_path / "resumed").touch()
    run_dir = runner.run(params, tmp_path, progress=False).run_dir
    assert (run_dir / "in.resume.lammps").exists()
    structure, profile = run_dir.structure(), run_dir.solid_profile()
    every = params.structure_every
    np.testing.assert_array_equal(structure["step"], np.arange(0, params.n_steps + 1, every))
    raw = [line for line in (run_dir / "structure.dat").read_text().splitlines() if not line.startswith("#")]
    assert len(raw) == len(structure)                     # the resume cut the file back before appending
    assert sorted(profile["step"].unique()) == list(structure["step"])
    assert (profile.groupby("step")["count"].sum() == params.n_disks).all()

    from lmpgran.analysis.run_analysis import analyze_run
    summary = analyze_run(run_dir.path, discard=10.0, n_bootstrap=0)
    assert summary["structure_source"] == "in-situ"
    window = structure[structure["step"] * params.time_step >= 10.0 - 1e-9]
    assert summary["n_structure_frames"] == len(window)
    assert summary["solid_fraction"] == pytest.approx(window["n_solid"].mean() / params.n_disks, rel=1e-12)
    assert summary["largest_solid_cluster"] == pytest.approx(window["largest_cluster"].mean(), rel=1e-12)


@pytest.mark.mpi
def test_two_ranks_give_the_same_structure_series(tmp_path):
    """mpirun -np 2 lmp (1 x 2 ranks: the tall box is cut across the bed, so contacts, psi and clusters
    cross ranks through the ghosts): the structure samples of the first tau equal one rank's exactly,
    before chaos separates the two runs (the series agree to 1e-6 there, test_runner)."""
    params = SOLID.replace(run_time=1.0, sample_interval=0.05, structure_interval=0.05, dump_interval=0.0)
    two = runner.run(params, tmp_path / "np2", engine="lmp", n_procs=2, progress=False).run_dir
    one = runner.run(params, tmp_path / "np1", progress=False).run_dir
    assert "1 by 2 by 1 MPI processor grid" in (two / "log.lammps").read_text()
    a, b = one.structure(), two.structure()
    assert len(a) == params.n_steps // params.structure_every + 1 and a["n_solid"].nunique() > 3           # the lattice is melting: the series moves
    np.testing.assert_array_equal(a[["step", "n_solid", "largest_cluster"]], b[["step", "n_solid", "largest_cluster"]])
    np.testing.assert_allclose(a["mean_psi6"], b["mean_psi6"], rtol=1e-9)
    pa, pb = one.solid_profile(), two.solid_profile()
    np.testing.assert_array_equal(pa[["step", "count", "solid"]], pb[["step", "count", "solid"]])
