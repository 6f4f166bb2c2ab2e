# Injected with -DCMAKE_PROJECT_INCLUDE by scripts/build_msgs.sh (and test_colcon.py) when building
# an interface package against the ROS 2 Jazzy wheels on PyPI, so that the packages' CMakeLists
# (ours and the vendored upstream ones) stay as on any ROS install: the wheels ship
# *__rosidl_generator_pyExport.cmake files naming include directories of the machine they were
# built on (/opt/python/...), and CMake's generate step rejects an imported target whose include
# directory does not exist. At the end of the top-level directory (after every find_package),
# drop only the directories that do not exist.
function(_ice_melt_drop_missing_includes)
  get_property(_imported DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(_t IN LISTS _imported)
    get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(_dirs)
      set(_kept "")
      foreach(_d IN LISTS _dirs)
        if(_d MATCHES "^\\$<" OR EXISTS "${_d}")
          list(APPEND _kept "${_d}")
        endif()
      endforeach()
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
    endif()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _ice_melt_drop_missing_includes)
