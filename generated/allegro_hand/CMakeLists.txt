# allegro_hand: the generated C of kanegen as a static library; generated, do not edit.
#
# From a C or C++ project (no Python needed):
#   add_subdirectory(path/to/allegro_hand allegro_hand)
#   target_link_libraries(my_target PRIVATE allegro_hand)
#   #include "allegro_hand.h"   (C99 and C++11..20: extern "C", KG_RESTRICT)
# -ffp-contract=fast lets the compiler fuse multiply-adds, as kanegen's own builds do.
cmake_minimum_required(VERSION 3.10)
project(allegro_hand LANGUAGES C)

add_library(allegro_hand STATIC allegro_hand.c)
target_include_directories(allegro_hand PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(allegro_hand PROPERTIES
    C_STANDARD 99
    C_STANDARD_REQUIRED ON
    C_EXTENSIONS OFF
    POSITION_INDEPENDENT_CODE ON)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(allegro_hand PRIVATE -ffp-contract=fast)
endif()
find_library(KG_LIBM m)
if(KG_LIBM)
    target_link_libraries(allegro_hand PUBLIC "${KG_LIBM}")
endif()
