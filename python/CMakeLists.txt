# The Python module bvhlab (docs/python.md): the extension _bvhlab and the package
# around it, laid out in ${CMAKE_BINARY_DIR}/python so that PYTHONPATH=build/PRESET/python
# imports it straight from the build tree.
#
# Debian's interpreter, where numpy, pandas and matplotlib are installed; the python3
# first on PATH may be another one. -DPython_EXECUTABLE=... picks a different one.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)   # Debian's pybind11-dev

set(_pkg ${CMAKE_BINARY_DIR}/python/bvhlab)
# NO_EXTRAS: no LTO pass over a link of every bvhlab library (minutes on 2 cores).
pybind11_add_module(_bvhlab NO_EXTRAS module.cpp)
# bvhlab_measure links the builders whole-archive, so their registrations come along.
target_link_libraries(_bvhlab PRIVATE bvhlab_measure)
set_target_properties(_bvhlab PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${_pkg})
# The static libraries' symbols stay inside the module: nothing else loaded into the
# interpreter can bind to them, nor they to another module's of the same name.
target_link_options(_bvhlab PRIVATE -Wl,--exclude-libs,ALL)

add_custom_command(OUTPUT ${_pkg}/__init__.py
                   COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/bvhlab/__init__.py ${_pkg}/__init__.py
                   DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bvhlab/__init__.py)
add_custom_target(bvhlab_python ALL DEPENDS ${_pkg}/__init__.py _bvhlab)

# make install: the package where Debian's /usr/bin/python3 looks for a prefix's own
# packages, PREFIX/lib/python3.X/dist-packages (on its sys.path for /usr/local, the
# default PREFIX; for another prefix, put that folder on PYTHONPATH).
set(BVHLAB_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "where make install puts the Python package bvhlab, relative to the prefix")
install(TARGETS _bvhlab LIBRARY DESTINATION ${BVHLAB_PYTHON_INSTALL_DIR}/bvhlab)
install(FILES bvhlab/__init__.py DESTINATION ${BVHLAB_PYTHON_INSTALL_DIR}/bvhlab)
