// The pair and gather loops for the build's baseline target (x86-64: SSE2, 2 lanes; elsewhere
// plain C++ on pairs of doubles). See kernel.hpp.
#define NLRHEO_KERNEL_W 2
#define NLRHEO_KERNEL_NS baseline
#if defined(__SSE2__)
#define NLRHEO_KERNEL_NAME "sse2"
#else
#define NLRHEO_KERNEL_NAME "generic"
#endif
#define NLRHEO_KERNEL_SET kBaselineKernels
#include "kernel_impl.inc"
