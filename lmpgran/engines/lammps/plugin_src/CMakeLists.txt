# Build the lmpgran plugin (fix bottom/reset, compute solid/atom) against a site LAMMPS (GPL-2.0-or-later).
#   cmake -S . -B build -DLAMMPS_INCLUDE_DIR=/path/to/lammps/src \
#         -DLAMMPS_VERSION_STRING="22 Jul 2025" -DCMAKE_CXX_COMPILER=mpicxx
#   cmake --build build        # -> build/bottomresetplugin.so
cmake_minimum_required(VERSION 3.16)
project(lmpgran_bottom_reset CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)          # -O3, like lmpgran plugin build's -O2
endif()
find_package(MPI REQUIRED COMPONENTS CXX)
set(LAMMPS_INCLUDE_DIR "" CACHE PATH "directory holding LAMMPS's fix.h, atom.h, ... (its src/)")
set(LAMMPS_VERSION_STRING "" CACHE STRING "version text LAMMPS prints, e.g. '22 Jul 2025'")
if(NOT LAMMPS_INCLUDE_DIR OR NOT LAMMPS_VERSION_STRING)
  message(FATAL_ERROR "set LAMMPS_INCLUDE_DIR and LAMMPS_VERSION_STRING")
endif()
add_library(bottomresetplugin MODULE fix_bottom_reset.cpp compute_solid_atom.cpp bottom_reset_plugin.cpp)
set_target_properties(bottomresetplugin PROPERTIES PREFIX "" CXX_STANDARD 17)
target_include_directories(bottomresetplugin PRIVATE ${LAMMPS_INCLUDE_DIR})
target_compile_definitions(bottomresetplugin PRIVATE LAMMPS_SMALLBIG
  LMPGRAN_LAMMPS_VERSION="${LAMMPS_VERSION_STRING}")
target_link_libraries(bottomresetplugin PRIVATE MPI::MPI_CXX)
