# cgarods::plugin: the Bullet side of cgarods. Its ABI depends on Bullet's precision, see
# include/cgarods/config.h.

add_library(cgarods_plugin src/plugin.cpp)
add_library(cgarods::plugin ALIAS cgarods_plugin)
set_target_properties(cgarods_plugin PROPERTIES
    EXPORT_NAME plugin
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
    POSITION_INDEPENDENT_CODE ON)

target_include_directories(cgarods_plugin PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(cgarods_plugin PUBLIC cxx_std_17)
target_link_libraries(cgarods_plugin PUBLIC cgarods::cga cgarods::Bullet)

# PUBLIC: every translation unit that includes a cgarods or Bullet header must agree on
# btScalar. cgarods::Bullet carries it too; stating it here keeps it visible on the plugin.
if(CGAROD_BULLET_DOUBLE)
    target_compile_definitions(cgarods_plugin PUBLIC BT_USE_DOUBLE_PRECISION)
endif()
target_compile_definitions(cgarods_plugin PRIVATE CGAROD_VERSION_STRING="${PROJECT_VERSION}")

cgarods_set_warnings(cgarods_plugin)
cgarods_set_sanitizers(cgarods_plugin)
