# mtp_flow: optical-flow estimators (OpenCV TV-L1 / DIS / Farneback and our own), ring buffer,
# dataset flow cache. Depends on OpenCV only (no torch), so flow tools build fast.
mtp_add_library(mtp_flow GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
                DEPS mtp_common ${OpenCV_LIBS} Threads::Threads)
if(OpenMP_CXX_FOUND)
  target_link_libraries(mtp_flow PUBLIC OpenMP::OpenMP_CXX)
endif()
# The flow kernels are float loops meant to vectorise: -O3 for this library only, and for our
# TV-L1 the float-math relaxations that let GCC vectorise sqrt and the error reduction (no
# -ffinite-math-only: NaN tests stay meaningful). The hot kernels are additionally compiled for
# x86-64-v3 (AVX2/FMA) and x86-64-v4 (AVX-512) by function multiversioning (target_clones in
# tvl1_fast.cc), picked at load time, so the binary stays portable to any x86-64 machine.
target_compile_options(mtp_flow PRIVATE $<$<CONFIG:Release>:-O3>)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/tvl1_fast.cc PROPERTIES COMPILE_OPTIONS
  "-fno-math-errno;-fno-trapping-math;-fassociative-math;-fno-signed-zeros;-ffp-contract=fast;-Wno-psabi")
