#include "vdb_particle_iso/repulsion.h"

#include <cmath>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace vpi {

namespace {

/// r_ij and |r_ij|^2, the same arithmetic for every caller (so E_ji computed by i and E_ij
/// computed by j agree bit for bit: r_ji = -r_ij exactly, and the squares are equal).
struct Offset
{
    double x, y, z, d2;
};

inline Offset offset(const openvdb::math::Vec3d& pi, const openvdb::math::Vec3d& pj)
{
    Offset r;
    r.x = pi[0] - pj[0];
    r.y = pi[1] - pj[1];
    r.z = pi[2] - pj[2];
    r.d2 = r.x * r.x + r.y * r.y + r.z * r.z;
    return r;
}

/// E_ij = alpha exp(-|r_ij|^2 / (2 sigma_i^2)) (W&H eq. 8), with invTwoSi2 = 0.5 / sigma_i^2.
inline double energyTerm(double alpha, double d2, double invTwoSi2)
{
    return alpha * std::exp(-d2 * invTwoSi2);
}

/// Position of @a i in @a list (@a count entries), -1 when absent. With SSE2 four entries at a
/// time: a list is a row of a fixed-capacity web (a multiple of 4 entries), so the entries past
/// the count can be read; they are masked out.
inline int find(const std::uint32_t* list, int count, std::uint32_t i)
{
#if defined(__SSE2__)
    const __m128i key = _mm_set1_epi32(std::int32_t(i));
    for (int m = 0; m < count; m += 4) {
        const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(list + m));
        unsigned hit = unsigned(_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(v, key))));
        if (count - m < 4) hit &= (1u << (count - m)) - 1u;
        if (hit) return m + __builtin_ctz(hit);
    }
    return -1;
#else
    for (int m = 0; m < count; ++m)
        if (list[m] == i) return m;
    return -1;
#endif
}

} // namespace

Repulsion computeRepulsion(std::uint32_t i, const openvdb::math::Vec3d* positions,
                           const double* sigma, const std::uint32_t* neighbors, int count,
                           double alpha)
{
    Repulsion out;
    const openvdb::math::Vec3d pi = positions[i];
    const double si2 = sigma[i] * sigma[i];
    const double invTwoSi2 = 0.5 / si2;
    double fx = 0.0, fy = 0.0, fz = 0.0, e = 0.0, de = 0.0;
    for (int k = 0; k < count; ++k) {
        const std::uint32_t j = neighbors[k];
        const Offset r = offset(pi, positions[j]);
        const double sj2 = sigma[j] * sigma[j];
        const double eij = energyTerm(alpha, r.d2, invTwoSi2);
        const double eji = energyTerm(alpha, r.d2, 0.5 / sj2);
        // sigma_i^2 (E_ij / sigma_i^2 + E_ji / sigma_j^2) = E_ij + (sigma_i/sigma_j)^2 E_ji
        const double w = eij + (si2 / sj2) * eji;
        fx += w * r.x;
        fy += w * r.y;
        fz += w * r.z;
        e += eij;
        de += r.d2 * eij;
    }
    out.force = openvdb::math::Vec3d(fx, fy, fz);
    out.energy = e;
    out.dEnergy = de / (si2 * sigma[i]);
    return out;
}

Repulsion repulsionEnergy(std::uint32_t i, const openvdb::math::Vec3d* positions,
                          const double* sigma, const std::uint32_t* neighbors, int count,
                          double alpha, double* terms)
{
    Repulsion out;
    const openvdb::math::Vec3d pi = positions[i];
    const double si2 = sigma[i] * sigma[i];
    const double invTwoSi2 = 0.5 / si2;
    double e = 0.0, de = 0.0;
    for (int k = 0; k < count; ++k) {
        const Offset r = offset(pi, positions[neighbors[k]]);
        const double eij = energyTerm(alpha, r.d2, invTwoSi2);
        terms[k] = eij;
        e += eij;
        de += r.d2 * eij;
    }
    out.energy = e;
    out.dEnergy = de / (si2 * sigma[i]);
    return out;
}

openvdb::math::Vec3d repulsionForce(std::uint32_t i, const openvdb::math::Vec3d* positions,
                                    const double* sigma, double alpha, const RepulsionTerms& web)
{
    const openvdb::math::Vec3d pi = positions[i];
    const double si2 = sigma[i] * sigma[i];
    const std::size_t stride = std::size_t(web.stride);
    const std::uint32_t* neighbors = web.ids + i * stride;
    const double* mine = web.terms + i * stride;
    double fx = 0.0, fy = 0.0, fz = 0.0;
    for (int k = 0, count = web.count[i]; k < count; ++k) {
        const std::uint32_t j = neighbors[k];
        const Offset r = offset(pi, positions[j]);
        const double sj2 = sigma[j] * sigma[j];
        // E_ji: j's own term for i when i is in j's list (webs are mostly symmetric).
        const int m = find(web.ids + j * stride, web.count[j], i);
        const double eji = m >= 0 ? web.terms[j * stride + std::size_t(m)]
                                  : energyTerm(alpha, r.d2, 0.5 / sj2);
        const double w = mine[k] + (si2 / sj2) * eji;   // as in computeRepulsion
        fx += w * r.x;
        fy += w * r.y;
        fz += w * r.z;
    }
    return openvdb::math::Vec3d(fx, fy, fz);
}

} // namespace vpi
