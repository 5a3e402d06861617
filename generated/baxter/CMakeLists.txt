# baxter: the generated C of kanegen as a static library; generated, do not edit.
#
# From a C or C++ project (no Python needed):
#   add_subdirectory(path/to/baxter baxter)
#   target_link_libraries(my_target PRIVATE baxter)
#   #include "baxter.h"   (C99 and C++11..20: extern "C", KG_RESTRICT)
# -ffp-contract=fast lets the compiler fuse multiply-adds, as kanegen's own builds do.
cmake_minimum_required(VERSION 3.10)
project(baxter LANGUAGES C)

add_library(baxter STATIC baxter.c baxter_part_1.c)
target_include_directories(baxter PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(baxter PROPERTIES
    C_STANDARD 99
    C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF
    POSITION_INDEPENDENT_CODE ON)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(baxter PRIVATE -ffp-contract=fast)
endif()
find_library(KG_LIBM m)
if(KG_LIBM)
    target_link_libraries(baxter PUBLIC "${KG_LIBM}")
endif()
