// vdb_particle_iso.h — the library in one include (vdb_particle_iso::core).
//
// extractIsosurface() (extract.h) is the whole method: a grid in, a mesh and its stats out. The
// stages are there for pipelines that drive them one by one: the volume and its field
// (volume.h, field.h), the seeds (seeding.h), the particle system (particle_settings.h,
// particle_system.h), the vertex budget (vertex_budget.h), the triangulation (triangulate.h),
// the surface fit (surface_fit.h) and the judging of a mesh (mesh_analysis.h,
// quality_report.h, self_check.h). Mesh and particle files, and meshes turned into level sets,
// are in vdb_particle_iso::io (mesh_io.h, point_io.h, atomic_file.h, mesh_to_volume.h).
#pragma once

#include "vdb_particle_iso/error.h"
#include "vdb_particle_iso/extract.h"
#include "vdb_particle_iso/field.h"
#include "vdb_particle_iso/geometry.h"
#include "vdb_particle_iso/mesh.h"
#include "vdb_particle_iso/mesh_analysis.h"
#include "vdb_particle_iso/particle_settings.h"
#include "vdb_particle_iso/particle_system.h"
#include "vdb_particle_iso/particles.h"
#include "vdb_particle_iso/progress.h"
#include "vdb_particle_iso/quality_report.h"
#include "vdb_particle_iso/sample_grids.h"
#include "vdb_particle_iso/seeding.h"
#include "vdb_particle_iso/self_check.h"
#include "vdb_particle_iso/setting_names.h"
#include "vdb_particle_iso/surface_fit.h"
#include "vdb_particle_iso/triangulate.h"
#include "vdb_particle_iso/version.h"
#include "vdb_particle_iso/vertex_budget.h"
#include "vdb_particle_iso/volume.h"
#include "vdb_particle_iso/warm_start.h"
