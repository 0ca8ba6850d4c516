# cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK_DIR=... [-DSANITIZE=list] -P consumer.cmake:
# installs the build to WORK_DIR/prefix, builds the consumer project against it with
# find_package, and runs it. A sanitizer build's libraries need the consumer built with the
# same -fsanitize.
file(REMOVE_RECURSE "${WORK_DIR}")
function(step)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()
step(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${WORK_DIR}/prefix")
foreach(f include/vdb_particle_iso/vdb_particle_iso.h include/vdb_particle_iso/version.h
          lib/cmake/vdb_particle_iso/vdb_particle_isoConfig.cmake
          lib/cmake/vdb_particle_iso/vdb_particle_isoConfigVersion.cmake)
  if(NOT EXISTS "${WORK_DIR}/prefix/${f}")
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
# Internal headers stay out of the package.
file(GLOB_RECURSE internal "${WORK_DIR}/prefix/include/vdb_particle_iso/neighbor_web.h"
                           "${WORK_DIR}/prefix/include/vdb_particle_iso/preview.h"
                           "${WORK_DIR}/prefix/include/vdb_particle_iso/samples.h")
if(internal)
  message(FATAL_ERROR "internal headers installed: ${internal}")
endif()
set(flags "")
if(SANITIZE)
  set(flags "-DCMAKE_CXX_FLAGS=-fsanitize=${SANITIZE}" "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=${SANITIZE}")
endif()
step(${CMAKE_COMMAND} -S "${SOURCE_DIR}" -B "${WORK_DIR}/build" -DCMAKE_BUILD_TYPE=Release
     "-DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix" ${flags})
step(${CMAKE_COMMAND} --build "${WORK_DIR}/build")
step("${WORK_DIR}/build/consumer" "${WORK_DIR}/sphere.ply")
if(NOT EXISTS "${WORK_DIR}/sphere.ply")
  message(FATAL_ERROR "the consumer wrote no mesh")
endif()
