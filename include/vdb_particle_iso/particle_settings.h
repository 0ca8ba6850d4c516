// particle_settings.h — every knob of the particle system (paper, sections 3-5), with its
// default and the reason for it. Lengths are in VOXELS (one voxel = Field::voxelLength() world
// units) unless a member says otherwise, so the defaults mean the same on any grid.
//
// validate() throws vpi::Error (Kind::InvalidSetting) with a one-line message naming the member
// ("ParticleSettings::scale must be a positive number, not -1").
#pragma once

namespace vpi {

/// Mean mesh edge over the desired radius sigma-hat of its particles at equilibrium (hexagonal
/// packing at E-hat = 0.8 alpha): the chord-error sizing's conversion (ParticleSettings::maxError).
inline constexpr double kEdgePerDesiredRadius = 1.5;

/// ParticleSettings::settleSpacing of the settled start, the default (the command's
/// --paper-start sets 0).
inline constexpr double kSettledStartSpacing = 0.9;

class Field;

struct ParticleSettings
{
    // --- level of detail (paper, section 4) -------------------------------------------------
    /// Global scale factor on the curvature-based desired radius: sigma-hat -> scale * c. A
    /// larger scale gives fewer, larger particles; the count falls roughly as 1/scale^2.
    double scale = 1.0;
    /// The distance from the mesh to the isosurface (voxels) as the level of detail: when
    /// positive, the desired radius follows the chord error of a triangle edge instead of the
    /// paper's ln(r) - 1. An edge h on a surface of curvature radius r stands off it by about
    /// h^2 / (8 r); sigma-hat = sqrt(8 r maxError / 3) / kEdgePerDesiredRadius (a margin of 3:
    /// the estimate reads the curvature at the particle's reach, gentler than the tightest
    /// between two particles), at most scale times the paper's target of a flat region
    /// (scale (ln rMax - 1), rMax the volume's largest extent in voxels) and the feature bound
    /// (featureCap). The surface error's RMS then comes out at about a quarter of maxError, its
    /// largest value at a few times maxError where the curvature changes within a triangle
    /// (creases, thin parts). 0: the paper's sizing.
    double maxError = 0.0;

    // --- repulsion (paper, section 3; Witkin & Heckbert 1994, eqs. 8-9) ----------------------
    /// Repulsion amplitude alpha of the Gaussian energy E_ij = alpha exp(-|r|^2 / (2 sigma_i^2)).
    double alpha = 1.0;

    /// Web range: j is a neighbor of i when |r_ij| < webRange * max(sigma_i, sigma_j). The
    /// paper uses 2; we default to 3 because at E-hat = 0.8 alpha the hexagonal packing puts the
    /// six nearest neighbors at about 2 sigma, right at the paper's cutoff, where they flicker
    /// in and out of the lists and make the energy jump by exp(-2) = 0.14 alpha each time (the
    /// system then never settles). At 3 sigma the jump is exp(-4.5) = 0.01 alpha.
    double webRange = 3.0;

    // --- curvature (paper, section 4) -------------------------------------------------------
    /// Probe distance epsilon (voxels) for the normals around a particle. 2 voxels: at 1 voxel
    /// the trilinearly interpolated gradient is too noisy to resolve radii of ~20 voxels.
    double epsilon = 2.0;
    /// Probe distance as a multiple of the particle's desired radius: particle i probes at
    /// epsilon_i = max(epsilon, probeReach * sigma-hat_i), about where its web neighbours sit
    /// (the hexagonal packing puts them near 2 sigma). The curvature is then measured over the
    /// extent the particle covers: a particle whose radius is set by the gentle curvature at its
    /// own position still sees a tight feature one neighbour away, shrinks, and draws particles
    /// to it. With a fixed probe, coarse particles beside a hole whose rim is tighter than their
    /// spacing never see the rim, and the triangulation caps the hole. On a surface of uniform
    /// curvature the estimate does not depend on the probe distance. 0: epsilon only.
    double probeReach = 2.0;
    /// Scale-independent bound on the desired radius: sigma-hat <= featureCap * the radius of
    /// the feature the particle is on (featureRadius, curvature.h: at saddles, the rims of holes
    /// and necks, the tightest curvature radius; on one-signed caps the gentler one; voxels).
    /// At 0.5 the neighbour spacing (about 2 sigma-hat) stays within that radius, an arc of 60
    /// degrees at most, whatever the scale: the level of detail coarsens the flat and gently
    /// curved parts but keeps enough particles around every hole and neck, and on every small
    /// closed component, for the triangulation to keep the topology.
    /// The paper's scale * c is below the bound at every radius r for scale <= 1
    /// (ln(r + e) - 1 < r / 2), so it binds only at coarse scales. Without it (0, the paper)
    /// coarse scales close holes (a torus comes out of genus 0) and leave small components too
    /// few particles for a triangle.
    /// At saddles the bound applies again after the smoothing of the targets
    /// (targetSmoothing), which can raise a target above it; on caps it does not
    /// (particle_system.cpp, System::motion).
    double featureCap = 0.5;
    /// featureRadius's test of a surface that bends in every direction (curvature.h): the weaker
    /// extreme directional curvature at least this fraction of the stronger.
    double bendRatio = 0.15;
    /// Smallest desired radius sigma-hat (voxels); the Euler update of sigma-hat is skipped when
    /// it would go below (paper, section 4). Half a voxel: finer than the data can resolve.
    double minDesiredRadius = 0.5;
    /// Repulsion radius sigma and desired radius sigma-hat of every seed (voxels): about half
    /// the seed spacing, so the dense seeds (one per crossing edge) start near E = E-hat.
    /// Used for the paper's start (settleSpacing 0).
    double initialRadius = 0.5;
    /// Start at about the density the particles settle at, instead of one particle per
    /// crossing edge: each seed's desired radius t is estimated from the curvature there (as
    /// the system would: probeReach, featureCap, minDesiredRadius; far probes past a kink of the
    /// field left out, curvature.h's valueTest), and the seeds are thinned, in their order, to a
    /// Poisson-disk set: a seed is dropped when a kept one facing the same way lies within
    /// settleSpacing * min(t_i, t_j) voxels. Kept seeds start with sigma = sigma-hat = t and
    /// that estimate. At 0.9 the start is a little denser than equilibrium, so the surplus dies
    /// as it does from the paper's start and few particles need to be born. Seeds that carry
    /// radii (an earlier run's particles) are all kept. 0: every seed at initialRadius, the
    /// paper's start (a seed per crossing edge, most of them dying in the first iterations).
    double settleSpacing = kSettledStartSpacing;
    /// Euler step of the desired radius, d(sigma-hat)/dt = -(sigma-hat - c) (paper, section 4),
    /// and of the repulsion radius (W&H eq. 10). 0.2: sigma-hat relaxes within a few
    /// iterations, which also paces the deaths of the surplus seeds.
    double radiusStep = 0.2;

    // --- adaptive repulsion radius and population (Witkin & Heckbert 1994, section 6) --------
    /// W&H eq. 10: sigma_dot = -rho (E - E_hat) / (dE/dsigma + beta), sigma in voxels.
    double rho = 15.0;
    double beta = 10.0;
    /// Desired energy E-hat as a fraction of alpha (W&H: E-hat = 0.8 alpha).
    double desiredEnergy = 0.8;
    /// "Near equilibrium" (W&H): speed |p_dot| < gamma * sigma. Only near-equilibrium particles
    /// may split or die. 0.5, not W&H's 4: our steps are at most maxMove * sigma long and at most
    /// 1 time unit, so a speed of 4 sigma is never reached and every particle, however fast it
    /// moves, would count as near equilibrium. On real models the ungated splits then outrun the
    /// deaths and the population grows without bound; with 0.5 it stays flat.
    double gamma = 0.5;
    /// Largest repulsion radius, as a multiple of the particle's desired radius: sigma <=
    /// maxRadiusRatio * sigma-hat. In W&H a particle whose radius outgrows its desired radius
    /// splits; ours split only near equilibrium and not at all once the population has settled
    /// (populationSettle), so without this cap a lone particle can grow far beyond its desired
    /// radius: it holds a hole open (its neighbours' energy with it balanced) and wanders, keeping
    /// the RMS displacement above positionTolerance long after everything else has settled and
    /// leaving the worst triangles of the mesh around it. 1.5: just above the death band's
    /// upper end, 1 / delta = 1.43, so a particle the size its neighbours expect is never held back.
    double maxRadiusRatio = 1.5;
    /// Fission energy test (W&H): a particle with sigma > sigma-hat splits only when its energy
    /// exceeds nu * E-hat. Our value: half the desired energy.
    double nu = 0.5;
    /// Death threshold (W&H delta = 0.7): a particle near equilibrium with sigma < delta *
    /// sigma-hat dies with probability 1 - sigma / (delta sigma-hat), drawn from a hash of its
    /// id and the iteration (deterministic).
    double delta = 0.7;
    /// Passes of smoothing of the curvature-radius target of sigma-hat over the web (each pass:
    /// harmonic mean of the particle's and its web neighbours' radii). The 8-probe estimate
    /// moves with the particle, and web neighbours' raw targets differ by more than the
    /// [delta, 1] band between death and fission, so unsmoothed neighbours keep splitting and
    /// dying. The harmonic mean keeps small radii (fine detail). 0: off.
    int targetSmoothing = 4;
    /// Births and deaths stop once births + deaths stayed at most populationTolerance * count
    /// for this many consecutive iterations, or the count moved by at most that much over this
    /// many iterations (a steady churn); the positions and radii then relax without the
    /// churn that otherwise keeps the particles creeping. 0: only populationDeadline stops them
    /// (with populationDeadline = 1 as well they never stop, as in W&H). Every run() starts with
    /// births and deaths allowed again.
    int populationSettle = 50;
    /// ... and at the latest after this share of maxIterations iterations of a run (with the
    /// default cap: after 300). On a small population one birth or death per iteration is
    /// already more than populationTolerance, and some systems never keep quiet for
    /// populationSettle iterations (a small surface at a coarse level of detail): they churn up
    /// to the iteration cap, and a child born just before it, too close to its neighbours, leaves
    /// bad triangles. With the deadline the remaining iterations relax a fixed population until
    /// equilibrium. The deadline counts in this maxIterations, also in
    /// a run with a smaller RunLimits::maxIterations: the vertex budget's 150-iteration rounds
    /// never reach it at the default cap. 1: no deadline. Must be in (0, 1].
    double populationDeadline = 0.5;

    // --- motion (paper, section 5) ----------------------------------------------------------
    /// Feedback phi(t) of the velocity equation: phiStart, plus phiIncrement every iteration.
    double phiStart = 1.0;
    double phiIncrement = 0.05;
    /// Cash-Karp local error tolerance per step (voxels).
    double tolerance = 1e-3;
    /// First step size of every particle (time units of the velocity equation).
    double initialStep = 0.1;
    /// Largest step size. The repulsion P is frozen during a step, so for the tangential motion
    /// the Cash-Karp step is one explicit Euler step of the coupled gradient flow of all the
    /// particles, and its 4th/5th order error estimate does not see that stiffness. The flow's
    /// fastest mode (neighbours moving against each other) has rate ~4.3 in the hexagonal packing
    /// at E-hat = 0.8 alpha (dimensionless: P scales with sigma), so Euler needs h < 0.46, and
    /// on real packings a little less. Above the limit the particles swing back and forth
    /// (consecutive displacements anti-parallel) at the maxMove clip and settle only once
    /// stability / phi falls below it. 0.3 leaves a margin.
    double maxStep = 0.3;
    /// The step is also kept below stability / phi (the explicit RK limit of the stiff phi * F
    /// term of the normal correction, paper section 5).
    double stability = 2.5;
    /// Largest displacement in one step, as a fraction of the particle's repulsion radius: the
    /// neighbours are frozen during a step, so a particle must not jump past them.
    double maxMove = 0.5;

    // --- termination (paper, section 5) -----------------------------------------------------
    /// Equilibrium (paper, section 5): for quietIterations consecutive iterations, births plus
    /// deaths at most populationTolerance * count, the RMS displacement (or, when smaller, the
    /// RMS displacement relative to the web neighbours' mean: a patch sliding as a whole changes
    /// no triangle) below positionTolerance voxels, and the 90th percentile over the particles
    /// of the relative change of sigma and of sigma-hat below radiusTolerance. A radius under
    /// one voxel has its change taken relative to one voxel instead: W&H eq. 10 moves sigma by
    /// the same absolute amount for the same energy noise whatever its size, so the relative
    /// change of sub-voxel particles stays above the tolerance from jitter alone and they would
    /// run into the iteration cap.
    double populationTolerance = 0.01;
    double positionTolerance = 0.02;
    double radiusTolerance = 5e-3;
    int quietIterations = 5;
    /// Guard: stop after this many iterations even without equilibrium.
    int maxIterations = 600;

    // --- implementation ---------------------------------------------------------------------
    /// Bins (voxels of the point grid) are webRange * sigma_max wide (paper, section 3: 2 sigma
    /// with its range of 2) but at most binCapFactor * webRange * median(sigma), so one huge
    /// particle cannot make the bins useless; searches then cover more rings of bins.
    double binCapFactor = 4.0;
    /// Worker threads (0: TBB's default). The result does not depend on it.
    int threads = 0;

    /// Checks that do not need the volume. @throw vpi::Error (InvalidSetting)
    void validate() const;
    /// Also checks epsilon against the volume's extent. @throw vpi::Error (InvalidSetting)
    void validate(const Field& field) const;
};

} // namespace vpi
