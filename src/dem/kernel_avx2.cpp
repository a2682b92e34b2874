// The pair and gather loops with AVX2, 4 lanes (x86-64 only; this file is compiled with
// -mavx2 and used only when the CPU has it). See kernel.hpp.
#if defined(__x86_64__)
#define NLRHEO_KERNEL_W 4
#define NLRHEO_KERNEL_NS avx2
#define NLRHEO_KERNEL_NAME "avx2"
#define NLRHEO_KERNEL_SET kAvx2Kernels
#include "kernel_impl.inc"
#endif
