# talos_reduced: the generated C of kanegen as a static library; generated, do not edit.
#
# From a C or C++ project (no Python needed):
#   add_subdirectory(path/to/talos_reduced talos_reduced)
#   target_link_libraries(my_target PRIVATE talos_reduced)
#   #include "talos_reduced.h"   (C99 and C++11..20: extern "C", KG_RESTRICT)
# -ffp-contract=fast lets the compiler fuse multiply-adds, as kanegen's own builds do.
cmake_minimum_required(VERSION 3.10)
project(talos_reduced LANGUAGES C)

add_library(talos_reduced STATIC talos_reduced.c talos_reduced_part_1.c talos_reduced_part_2.c talos_reduced_part_3.c)
target_include_directories(talos_reduced PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(talos_reduced PROPERTIES
    C_STANDARD 99
    C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF
    POSITION_INDEPENDENT_CODE ON)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(talos_reduced PRIVATE -ffp-contract=fast)
endif()
find_library(KG_LIBM m)
if(KG_LIBM)
    target_link_libraries(talos_reduced PUBLIC "${KG_LIBM}")
endif()
