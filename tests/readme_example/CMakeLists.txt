# Builds the embedding example of README.md against an installed cgarods, so that the example
# can never rot: the readme_example ctest configures this project, which cuts the C++ block
# between <!-- embedding-example --> and <!-- /embedding-example --> out of the README.
cmake_minimum_required(VERSION 3.21)
project(cgarods_readme_example LANGUAGES CXX)

if(NOT CGAROD_README)
    message(FATAL_ERROR "pass -DCGAROD_README=<path to README.md>")
endif()
file(READ "${CGAROD_README}" readme)
string(REGEX MATCH "<!-- embedding-example -->[^`]*```cpp\n(.*)```[^`]*<!-- /embedding-example -->" found "${readme}")
if(NOT found)
    message(FATAL_ERROR "README.md has no ```cpp block between the embedding-example markers")
endif()
file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/readme_example.cpp" "${CMAKE_MATCH_1}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${CGAROD_README}")

find_package(cgarods REQUIRED)
add_executable(readme_example "${CMAKE_CURRENT_BINARY_DIR}/readme_example.cpp")
target_link_libraries(readme_example PRIVATE cgarods::bullet)
