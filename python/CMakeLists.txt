# python: the `freefloat` Python package (docs/python.md): the environment,
# the env pool and the policies for people who bring their own learner. A
# pybind11 extension (`freefloat._core`) plus the pure-Python package around
# it (Gymnasium integration, spaces), laid out in the build tree as
# build/python/freefloat/ so that PYTHONPATH=build/python imports it, and
# installed by `cmake --install` into the interpreter's site-packages.
#
# Built against Debian's interpreter (/usr/bin/python3, where python3-numpy
# and python3-torch live) unless FREEFLOAT_PYTHON_EXECUTABLE names another.
set(FREEFLOAT_PYTHON_EXECUTABLE "" CACHE FILEPATH
    "Python interpreter the module is built for (default: /usr/bin/python3 where it exists)")
if(FREEFLOAT_PYTHON_EXECUTABLE)
  set(Python3_EXECUTABLE ${FREEFLOAT_PYTHON_EXECUTABLE})
elseif(EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(WARNING "freefloat Python module not built: needs python3-dev and pybind11-dev "
                  "(scripts/install-deps.sh installs them)")
  return()
endif()
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy"
                RESULT_VARIABLE numpy_missing OUTPUT_QUIET ERROR_QUIET)
if(numpy_missing)
  message(WARNING "freefloat Python module not built: ${Python3_EXECUTABLE} cannot import numpy "
                  "(Debian python3-numpy; scripts/install-deps.sh installs it)")
  return()
endif()

set(FREEFLOAT_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/freefloat)
file(GLOB FREEFLOAT_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(freefloat_python MODULE NO_EXTRAS ${FREEFLOAT_PYTHON_SOURCES})
set_target_properties(freefloat_python PROPERTIES
  OUTPUT_NAME _core
  LIBRARY_OUTPUT_DIRECTORY ${FREEFLOAT_PYTHON_PACKAGE_DIR}
  CXX_VISIBILITY_PRESET hidden)
target_compile_definitions(freefloat_python PRIVATE FREEFLOAT_VERSION="${PROJECT_VERSION}")
target_link_libraries(freefloat_python PRIVATE
  freefloat_flags freefloat::envs freefloat::policy freefloat::client freefloat::training
  freefloat::common)

# The pure-Python files beside the extension, copied on every build so an
# edit shows up without reconfiguring.
file(GLOB FREEFLOAT_PYTHON_FILES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/freefloat/*.py ${CMAKE_CURRENT_SOURCE_DIR}/freefloat/*.pyi
     ${CMAKE_CURRENT_SOURCE_DIR}/freefloat/py.typed)
set(copied_files)
foreach(f ${FREEFLOAT_PYTHON_FILES})
  get_filename_component(name ${f} NAME)
  add_custom_command(OUTPUT ${FREEFLOAT_PYTHON_PACKAGE_DIR}/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${FREEFLOAT_PYTHON_PACKAGE_DIR}/${name}
                     DEPENDS ${f} VERBATIM)
  list(APPEND copied_files ${FREEFLOAT_PYTHON_PACKAGE_DIR}/${name})
endforeach()
add_custom_target(freefloat_python_files ALL DEPENDS ${copied_files})
add_dependencies(freefloat_python freefloat_python_files)

# Site-packages of the interpreter, relative to CMAKE_INSTALL_PREFIX (so
# `cmake --install --prefix P` honours P): lib/python3.X/dist-packages where
# the interpreter's path has dist-packages (Debian: /usr/local/lib/python3.X/
# dist-packages is on its path), lib/python3.X/site-packages elsewhere.
if(NOT FREEFLOAT_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c
      "import sys; v='%d.%d' % sys.version_info[:2]; d='dist-packages' if any(p.endswith('dist-packages') for p in sys.path) else 'site-packages'; print('lib/python' + v + '/' + d)"
    OUTPUT_VARIABLE site_dir OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(FREEFLOAT_PYTHON_INSTALL_DIR ${site_dir} CACHE PATH
      "Where cmake --install puts the freefloat package (relative: under CMAKE_INSTALL_PREFIX)")
endif()
install(TARGETS freefloat_python LIBRARY DESTINATION ${FREEFLOAT_PYTHON_INSTALL_DIR}/freefloat)
install(FILES ${FREEFLOAT_PYTHON_FILES} DESTINATION ${FREEFLOAT_PYTHON_INSTALL_DIR}/freefloat)

set(FREEFLOAT_PYTHON_BUILD_DIR ${CMAKE_BINARY_DIR}/python PARENT_SCOPE)
set(FREEFLOAT_PYTHON_INTERPRETER ${Python3_EXECUTABLE} PARENT_SCOPE)
