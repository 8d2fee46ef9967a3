# The compiled core of hid_drake (C++17, Eigen, nanobind), built by `pip install .`
# through scikit-build-core: Eigen comes from the cmeel-eigen build requirement,
# nanobind from its own; nothing needs to be installed by hand.
cmake_minimum_required(VERSION 3.18)
project(hid_drake_core LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)

# cmeel packages (cmeel-eigen) install a CMake prefix inside site-packages
execute_process(COMMAND "${Python_EXECUTABLE}" -m cmeel cmake
                OUTPUT_VARIABLE CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE CMEEL_RESULT)
if(CMEEL_RESULT EQUAL 0)
  list(APPEND CMAKE_PREFIX_PATH ${CMEEL_PREFIX})
endif()
find_package(Eigen3 3.4 REQUIRED CONFIG)

execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE)
find_package(nanobind CONFIG REQUIRED)

option(HID_DRAKE_SANITIZE "build with AddressSanitizer and UBSan" OFF)

nanobind_add_module(_core NB_STATIC cascade.cpp task_rows.cpp noise.cpp hydraulics.cpp
                    contact_wrench.cpp imu_reading.cpp
                    bindings.cpp bindings_simulation.cpp)
target_link_libraries(_core PRIVATE Eigen3::Eigen)
target_compile_options(_core PRIVATE -Wall -Wextra)
if(HID_DRAKE_SANITIZE)
  # nonnull-attribute off: nanobind's Eigen caster memcpy's an empty vector from its null
  # data pointer (size 0, harmless); every other UBSan check stays on
  target_compile_options(_core PRIVATE -fsanitize=address,undefined -fno-sanitize=nonnull-attribute
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(_core PRIVATE -fsanitize=address,undefined)
endif()
install(TARGETS _core LIBRARY DESTINATION hid_drake)
