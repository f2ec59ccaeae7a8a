cmake_minimum_required(VERSION 3.16)
project(thymio_adapt_msgs)

# Two ways to build this folder:
#  * colcon / ament_cmake in a ROS 2 Jazzy workspace (nothing special happens), or
#  * `pip install ./msg_defs` with the PyPI ROS 2 wheels (scikit-build-core, see
#    pyproject.toml); then SKBUILD is defined and the wheel-specific fixes below apply.

if(NOT CMAKE_C_STANDARD)
  set(CMAKE_C_STANDARD 99)
endif()
if(NOT CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 17)
endif()
if(CMAKE_COMPILER_IS_GNUCXX OR CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_compile_options(-Wall -Wextra -Wpedantic)
endif()

if(SKBUILD)
  # The generated libraries are installed into <prefix>/lib and the Python extensions into
  # <prefix>/lib/pythonX.Y/site-packages/thymio_adapt_msgs. The PyPI wheels set no RPATH
  # (their .pth bootstrapper re-executes Python with LD_LIBRARY_PATH=<prefix>/lib); give our
  # own libraries a relative RPATH too, so that the import does not depend on it.
  set(CMAKE_INSTALL_RPATH "$ORIGIN;$ORIGIN/../../..")
  set(CMAKE_BUILD_WITH_INSTALL_RPATH OFF)
  # Linter tests are not built for a wheel.
  set(BUILD_TESTING OFF CACHE BOOL "" FORCE)

  # The ROS wheels put their CMake configs and the ament resource index under the prefix they
  # were installed into (<prefix>/share/...): the venv itself with --no-build-isolation, or
  # pip's temporary build environment with build isolation. Neither is on CMake's search path
  # nor in AMENT_PREFIX_PATH, so derive the prefix from where ament_package was installed
  # (<prefix>/lib/pythonX.Y/site-packages/ament_package) and from the interpreter's prefix.
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import pathlib, sys, ament_package; print(pathlib.Path(ament_package.__file__).resolve().parents[4]); print(sys.prefix)"
    OUTPUT_VARIABLE _thymio_ros_prefixes
    OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _thymio_result)
  if(NOT _thymio_result EQUAL 0)
    message(FATAL_ERROR "thymio_adapt_msgs: cannot import ament_package with ${Python3_EXECUTABLE}; "
      "install the build requirements of pyproject.toml (or build with build isolation)")
  endif()
  string(REPLACE "\n" ";" _thymio_ros_prefixes "${_thymio_ros_prefixes}")
  list(REMOVE_DUPLICATES _thymio_ros_prefixes)
  message(STATUS "thymio_adapt_msgs: ROS wheel prefixes: ${_thymio_ros_prefixes}")
  list(PREPEND CMAKE_PREFIX_PATH ${_thymio_ros_prefixes})
  set(_thymio_ament_prefix_path "$ENV{AMENT_PREFIX_PATH}")
  foreach(_prefix IN LISTS _thymio_ros_prefixes)
    if(_thymio_ament_prefix_path STREQUAL "")
      set(_thymio_ament_prefix_path "${_prefix}")
    else()
      set(_thymio_ament_prefix_path "${_prefix}:${_thymio_ament_prefix_path}")
    endif()
  endforeach()
  set(ENV{AMENT_PREFIX_PATH} "${_thymio_ament_prefix_path}")
endif()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Genome.msg"
  "msg/Memome.msg"
  "msg/FitnessRecord.msg"
  "msg/Proximity.msg"
  "msg/WheelTargets.msg"
  "msg/ArenaTick.msg"
  "msg/SimWheels.msg"
  "msg/SocialProgress.msg"
  "msg/DlesEvaluation.msg"
  "msg/DlesGenerationBest.msg"
  "msg/NeatFitnessRecord.msg"
  "msg/NeatGenome.msg"
  DEPENDENCIES builtin_interfaces
)

# The PyPI wheels' exported CMake targets (<pkg>::<pkg>__rosidl_generator_py) carry the
# include directories of the machine that built them (/opt/python/cp311-cp311/...), which do
# not exist here, and CMake refuses to generate with a non-existent imported include path.
# Drop such entries. Only paths that do not exist are removed, so a regular Jazzy install
# (whose paths all exist) is left untouched.
get_directory_property(_thymio_imported_targets IMPORTED_TARGETS)
foreach(_tgt IN LISTS _thymio_imported_targets)
  get_target_property(_incs ${_tgt} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _incs)
    continue()
  endif()
  set(_kept "")
  set(_dropped FALSE)
  foreach(_inc IN LISTS _incs)
    if(_inc MATCHES "^/opt/python/" AND NOT EXISTS "${_inc}")
      set(_dropped TRUE)
    else()
      list(APPEND _kept "${_inc}")
    endif()
  endforeach()
  if(_dropped)
    message(STATUS "thymio_adapt_msgs: dropping non-existent include dirs of ${_tgt}")
    set_target_properties(${_tgt} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

if(SKBUILD)
  # Keep paths of the temporary pip build environment out of the installed files:
  # * the exported Python/NumPy include directories of the generated Python library are only
  #   needed inside this build;
  # * the parent prefix path marker is written from AMENT_PREFIX_PATH; the dependencies live
  #   in the same prefix the wheel is installed into, which ament spells "{prefix}".
  set(_gen_py_target ${PROJECT_NAME}__rosidl_generator_py)
  if(TARGET ${_gen_py_target})
    get_target_property(_incs ${_gen_py_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_incs)
      set(_build_only "")
      foreach(_inc IN LISTS _incs)
        list(APPEND _build_only "$<BUILD_INTERFACE:${_inc}>")
      endforeach()
      set_target_properties(${_gen_py_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_build_only}")
    endif()
  endif()
  set(ENV{AMENT_PREFIX_PATH} "${CMAKE_INSTALL_PREFIX}")
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
