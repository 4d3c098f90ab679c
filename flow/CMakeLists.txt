# mtp_flow: optical-flow estimators (OpenCV TV-L1 / DIS / Farneback and our own), ring buffer,
# dataset flow cache. Depends on OpenCV only (no torch), so flow tools build fast.
mtp_add_library(mtp_flow GLOB ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
                DEPS mtp_common ${OpenCV_LIBS} Threads::Threads)
if(OpenMP_CXX_FOUND)
  target_link_libraries(mtp_flow PUBLIC OpenMP::OpenMP_CXX)
endif()
