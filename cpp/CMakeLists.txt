# seer_infer: loads an exported seer model (model.pt) through libtorch and runs a batch.
#
#   cmake -S cpp -B build/cpp -DCMAKE_PREFIX_PATH="$(python -c 'import torch; print(torch.utils.cmake_prefix_path)')"
#   cmake --build build/cpp
#
# It builds against the libtorch inside the installed torch wheel; with a CUDA wheel (and
# the CUDA toolkit that its CMake config asks for) `--device cuda` runs on the GPU.
cmake_minimum_required(VERSION 3.18)
project(seer_infer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Torch REQUIRED)

add_executable(seer_infer seer_infer.cpp)
target_link_libraries(seer_infer PRIVATE ${TORCH_LIBRARIES})
target_compile_options(seer_infer PRIVATE -Wall -Wextra)
if(TORCH_CUDA_LIBRARIES)  # a CUDA libtorch: --cuda-graph captures the model in a CUDA graph
  target_compile_definitions(seer_infer PRIVATE SEER_WITH_CUDA)
endif()
# The wheels' libtorch is built with the old C++ ABI flag of their own; TORCH_CXX_FLAGS
# carries it.
set_property(TARGET seer_infer APPEND_STRING PROPERTY COMPILE_FLAGS " ${TORCH_CXX_FLAGS}")
# Find libtorch at run time where the wheel keeps it.
set_target_properties(seer_infer PROPERTIES BUILD_RPATH "${TORCH_INSTALL_PREFIX}/lib")
