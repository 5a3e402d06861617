/*
 * kg_common.h: portability macros of every kanegen-generated header.
 * Plain C, copied unchanged into each generated package; compiles as C99 and as
 * C++11 to C++20.
 *
 *   KG_RESTRICT        `restrict` in C99, the compiler's extension in C++ (which has
 *                      no restrict keyword), nothing elsewhere.
 *   KG_EXTERN_C_BEGIN  `extern "C" {` in C++, nothing in C; KG_EXTERN_C_END closes it.
 *   KG_PIECE           a piece of a large generated function
 *                      (codegen/emit/backends/c/chunks.py): kept out of its caller
 *                      where the compiler has a way to say so, and with GCC without
 *                      the straight-line (SLP) vectorizer, which took two thirds of
 *                      gcc -O3's time on solo12's pieces and did not make them faster.
 */
#ifndef KG_COMMON_H
#define KG_COMMON_H

#ifndef KG_RESTRICT
#if defined(__cplusplus)
#if defined(__GNUC__) || defined(__clang__)
#define KG_RESTRICT __restrict__
#elif defined(_MSC_VER)
#define KG_RESTRICT __restrict
#else
#define KG_RESTRICT
#endif
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 199901L
#define KG_RESTRICT restrict
#else
#define KG_RESTRICT
#endif
#endif

#ifdef __cplusplus
#define KG_EXTERN_C_BEGIN extern "C" {
#define KG_EXTERN_C_END }
#else
#define KG_EXTERN_C_BEGIN
#define KG_EXTERN_C_END
#endif

#ifndef KG_PIECE
#if defined(__GNUC__) && !defined(__clang__)
#define KG_PIECE __attribute__((noinline, optimize("no-tree-slp-vectorize")))
#elif defined(__clang__)
#define KG_PIECE __attribute__((noinline))
#elif defined(_MSC_VER)
#define KG_PIECE __declspec(noinline)
#else
#define KG_PIECE
#endif
#endif

#endif /* KG_COMMON_H */
