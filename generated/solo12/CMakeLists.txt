# solo12: the generated C of kanegen as a static library; generated, do not edit.
#
# From a C or C++ project (no Python needed):
#   add_subdirectory(path/to/solo12 solo12)
#   target_link_libraries(my_target PRIVATE solo12)
#   #include "solo12.h"   (C99 and C++11..20: extern "C", KG_RESTRICT)
# -ffp-contract=fast lets the compiler fuse multiply-adds, as kanegen's own builds do.
cmake_minimum_required(VERSION 3.10)
project(solo12 LANGUAGES C)

add_library(solo12 STATIC solo12.c solo12_part_1.c solo12_part_2.c solo12_part_3.c)
target_include_directories(solo12 PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(solo12 PROPERTIES
    C_STANDARD 99
    C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF
    POSITION_INDEPENDENT_CODE ON)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(solo12 PRIVATE -ffp-contract=fast)
endif()
find_library(KG_LIBM m)
if(KG_LIBM)
    target_link_libraries(solo12 PUBLIC "${KG_LIBM}")
endif()
