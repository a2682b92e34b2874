// The pair and gather loops with AVX-512F, 8 lanes (x86-64 only; this file is compiled with
// -mavx512f and used only when the CPU has it). See kernel.hpp.
#if defined(__x86_64__)
#define NLRHEO_KERNEL_W 8
#define NLRHEO_KERNEL_NS avx512
#define NLRHEO_KERNEL_NAME "avx512"
#define NLRHEO_KERNEL_SET kAvx512Kernels
#include "kernel_impl.inc"
#endif
