// What the CPU running the process can do, for the kernels that choose their instruction set at run
// time (the EKF correction, Lucas-Kanade, the anchor refinement): one answer, asked once.
#pragma once

namespace mono_msckf {

// True on an x86 CPU with AVX2 and FMA; false elsewhere.
bool cpuHasAvx2Fma();

}  // namespace mono_msckf
