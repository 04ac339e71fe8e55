# cgarods tests. Labels: cga (algebra unit tests), plugin (Bullet plugin), fem and warping (the
# rod), bullet (rods in Bullet worlds), fcl, render (rendering, scenes, the command), parallel
# (rods on many threads), stress (numerical stability, short), contact (contacts that hold,
# measured from the geometry), cosserat (the Cosserat rod against analytic references), golden (two demos hashed bit for bit), build (packaging:
# installed-package consumer, precision ABI guard).
enable_testing()

find_package(GTest REQUIRED)
include(GoogleTest)

# cgarods_test_suite(NAME DIR LIBRARY LABEL [PROPERTY VALUE...]): a GoogleTest executable NAME
# from DIR/*.cpp linked to LIBRARY, its tests discovered under LABEL (with the extra test
# properties); nothing when DIR has no sources.
function(cgarods_test_suite name dir library label)
    file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
    if(NOT sources)
        message(STATUS "cgarods: tests/${dir}/*.cpp is empty, no ${name}")
        return()
    endif()
    add_executable(${name} ${sources})
    target_link_libraries(${name} PRIVATE ${library} GTest::gtest_main)
    cgarods_set_warnings(${name})
    cgarods_set_sanitizers(${name})
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label} ${ARGN})
    cgarods_test_programs(${label} ${name})
endfunction()

# cgarods_test_programs(LABEL TARGET...): the programs LABEL's tests run, built by the target
# cgarods_tests_LABEL (and cgarods_tests: every label's), so that a pass that runs some labels
# builds those and not the benchmarks and tools (tools/test.sh --sanitize, --float).
function(cgarods_test_programs label)
    set_property(GLOBAL APPEND PROPERTY CGAROD_TEST_PROGRAMS_${label} ${ARGN})
endfunction()

# ---- The references and the Bullet scene (tools/reference, tools/bullet_scene) ---------------
#
# Tests and tools share them; tools/CMakeLists.txt adds them, and here they are added when the
# tools are off (CGAROD_BUILD_TOOLS=OFF), so the tests never need the tools' dependencies.

if(NOT TARGET cgarods_reference)
    add_subdirectory(${PROJECT_SOURCE_DIR}/tools/reference ${PROJECT_BINARY_DIR}/tools/reference)
endif()
if(NOT TARGET cgarods_bullet_scene)
    add_subdirectory(${PROJECT_SOURCE_DIR}/tools/bullet_scene ${PROJECT_BINARY_DIR}/tools/bullet_scene)
endif()

# ---- cga_tests: tests/cga/*.cpp ---------------------------------------------------------------

cgarods_test_suite(cga_tests cga cgarods::cga cga)
if(TARGET cga_tests)
    target_link_libraries(cga_tests PRIVATE Eigen3::Eigen)
    # Every Gaalop script's SHA-256 must be in its generated header.
    add_test(NAME cga_kernel_script_hashes
        COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cga/check_kernel_hashes.cmake)
    set_tests_properties(cga_kernel_script_hashes PROPERTIES LABELS cga)
endif()

# ---- plugin_tests: tests/plugin/*.cpp ---------------------------------------------------------

cgarods_test_suite(plugin_tests plugin cgarods::bullet plugin)
if(TARGET plugin_tests)
    if(CGAROD_BULLET_DOUBLE)
        target_compile_definitions(plugin_tests PRIVATE CGAROD_EXPECT_BULLET_DOUBLE=1)
    else()
        target_compile_definitions(plugin_tests PRIVATE CGAROD_EXPECT_BULLET_DOUBLE=0)
    endif()
    # The Bullet version the build was configured against, as btGetVersion() gives it (the
    # package's BULLET_VERSION_STRING "3.24" -> 324); 0 when the package does not say.
    set(_bullet_version 0)
    if(BULLET_VERSION_STRING MATCHES "^([0-9]+)\\.([0-9]+)")
        math(EXPR _bullet_version "${CMAKE_MATCH_1} * 100 + ${CMAKE_MATCH_2}")
    endif()
    target_compile_definitions(plugin_tests PRIVATE CGAROD_EXPECT_BULLET_VERSION=${_bullet_version})
endif()

# ---- rod_tests: tests/plugin/rod/*.cpp (label fem) ------------------------------------------

cgarods_test_suite(rod_tests plugin/rod cgarods_reference fem)
if(TARGET rod_tests)
    # Tests write scratch files (TetGen meshes) here.
    target_compile_definitions(rod_tests PRIVATE CGAROD_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/rod_tmp")
endif()

# ---- cosserat_tests: tests/plugin/rod/cosserat/*.cpp (label cosserat) -------------------------

cgarods_test_suite(cosserat_tests plugin/rod/cosserat cgarods_reference cosserat)

# ---- warping_tests: tests/plugin/rod/warping/*.cpp (label warping) ---------------------------

cgarods_test_suite(warping_tests plugin/rod/warping cgarods_reference warping)

# ---- bullet_tests: tests/plugin/bullet/*.cpp (label bullet): rods in Bullet worlds ------------

cgarods_test_suite(bullet_tests plugin/bullet cgarods_bullet_scene bullet)
if(TARGET bullet_tests)
    target_link_libraries(bullet_tests PRIVATE cgarods_reference)
endif()

# ---- reference_tests: tests/tools/reference/*.cpp (label fem): the references themselves ----

cgarods_test_suite(reference_tests tools/reference cgarods_reference fem)

# ---- fcl_tests: tests/plugin/fcl/*.cpp (label fcl): rods against FCL geometry ---------------

if(TARGET cgarods_fcl)
    cgarods_test_suite(fcl_tests plugin/fcl cgarods::fcl fcl)
    # The tests run the FCL back-end inside Bullet worlds (the back-end itself links no Bullet)
    # and share the Bullet tests' set-ups (bullet_test_util.h).
    target_link_libraries(fcl_tests PRIVATE cgarods::bullet cgarods_bullet_scene cgarods_reference)
else()
    # Built without FCL: the label's tests are skipped, not failed.
    add_test(NAME fcl_tests_skipped COMMAND ${CMAKE_COMMAND} -E echo "cgarods built with CGAROD_WITH_FCL=OFF")
    set_tests_properties(fcl_tests_skipped PROPERTIES LABELS fcl DISABLED TRUE)
endif()

# ---- render_tests: tests/plugin/render/*.cpp (label render): rendering and video ------------

# Tests that start Mesa (EGL): LeakSanitizer sees llvmpipe's JIT code's process-lifetime
# allocations with no module to suppress them by (tools/lsan.supp has the named ones), so their
# leak check is off; ASan and UBSan stay on.
set(_mesa_env "ASAN_OPTIONS=string_append::detect_leaks=0")
if(TARGET cgarods_render)
    cgarods_test_suite(render_tests plugin/render cgarods::render render ENVIRONMENT_MODIFICATION "${_mesa_env}")
    # It shares the Bullet tests' set-ups (bullet_test_util.h).
    target_link_libraries(render_tests PRIVATE cgarods::video opencv_core opencv_videoio cgarods_bullet_scene cgarods_reference)
else()
    # Built without video: the rendering tests are skipped, not failed.
    add_test(NAME render_tests_skipped COMMAND ${CMAKE_COMMAND} -E echo "cgarods built with CGAROD_WITH_VIDEO=OFF")
    set_tests_properties(render_tests_skipped PROPERTIES LABELS render DISABLED TRUE)
endif()

# ---- scene_tests and the cgarods command (label render) -------------------------------------
#
# The scenes, the command's exit codes on bad input, and every bundled demo headless through the
# command for a tenth of a simulated second (each demo's first second runs in contact_tests,
# DemoContact, with its penetration measured: here the command's own path is what is tested).

if(TARGET cgarods_scene)
    cgarods_test_suite(scene_tests tools cgarods_scene render)
    # tools/test_export.cpp runs the command (--export, --sheet) and reads back what it wrote.
    find_package(nlohmann_json 3 REQUIRED CONFIG)
    target_link_libraries(scene_tests PRIVATE nlohmann_json::nlohmann_json)
    target_compile_definitions(scene_tests PRIVATE CGAROD_CLI="$<TARGET_FILE:cgarods>")
    add_dependencies(scene_tests cgarods)
    cgarods_test_programs(render cgarods)
    set(_expect ${CMAKE_CURRENT_SOURCE_DIR}/tools/expect_exit.cmake)
    set(_bad ${CMAKE_CURRENT_SOURCE_DIR}/tools/scenes)
    set(_regex_bad_material "rods\\[0\\]\\.material\\.E: must be in")
    set(_regex_bad_vector "bodies\\[0\\]\\.shape\\.half_extents: must be an array of 3 numbers")
    set(_regex_bad_camera "camera\\.fov: must be in \\[1, 179\\], got 200")
    set(_regex_bad_json "bad_json\\.json: not JSON")
    foreach(_name bad_material bad_vector bad_camera bad_json)
        add_test(NAME cgarods_refuses_${_name}
            COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:cgarods>;run;${_bad}/${_name}.json" -DCODE=2
                "-DREGEX=${_regex_${_name}}" -P ${_expect})
        set_tests_properties(cgarods_refuses_${_name} PROPERTIES LABELS render)
    endforeach()
    add_test(NAME cgarods_refuses_a_missing_scene
        COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:cgarods>;run;no_such_scene" -DCODE=2
            "-DREGEX=no_such_scene: cannot be opened" -P ${_expect})
    add_test(NAME cgarods_refuses_a_bad_option
        COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:cgarods>;run;rod_on_boxes;--seconds;-1" -DCODE=2 -P ${_expect})
    add_test(NAME cgarods_list COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:cgarods>;list" -DCODE=0
        "-DREGEX=rod_on_boxes" -P ${_expect})
    add_test(NAME cgarods_info COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:cgarods>;info;hanging_box" -DCODE=0
        "-DREGEX=rods: 2" -P ${_expect})
    set_tests_properties(cgarods_refuses_a_missing_scene cgarods_refuses_a_bad_option cgarods_list cgarods_info
        PROPERTIES LABELS render)
    if(TARGET cgarods_render)
        # Recording: a video and PNGs from the command; where EGL cannot start (GLVND given no
        # vendor), a clear error, and the same run without recording still works.
        set(_video ${CMAKE_CURRENT_BINARY_DIR}/cgarods_record_test.mp4)
        add_test(NAME cgarods_records_a_video
            COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:cgarods>;run;tilted_plane;--seconds;1;--record;${_video};--fps;20;--width;320;--height;240;--png-every;10"
                -DCODE=0 "-DREGEX=recorded 21 frames of 320 x 240.*to .*cgarods_record_test.mp4, 3 PNGs" -P ${_expect})
        add_test(NAME cgarods_without_egl_refuses_to_record
            COMMAND ${CMAKE_COMMAND} -E env __EGL_VENDOR_LIBRARY_DIRS=/nonexistent
                ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:cgarods>;run;tilted_plane;--seconds;0.1;--record;${_video}" -DCODE=2
                "-DREGEX=cannot record: EGL: " -P ${_expect})
        add_test(NAME cgarods_without_egl_runs_headless
            COMMAND ${CMAKE_COMMAND} -E env __EGL_VENDOR_LIBRARY_DIRS=/nonexistent
                ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:cgarods>;run;tilted_plane;--seconds;0.1" -DCODE=0 -P ${_expect})
        set_tests_properties(cgarods_records_a_video cgarods_without_egl_refuses_to_record cgarods_without_egl_runs_headless
            PROPERTIES LABELS render ENVIRONMENT_MODIFICATION "${_mesa_env}")
    endif()
    file(GLOB _demos CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/demos/scenes/*.json)
    foreach(_demo ${_demos})
        get_filename_component(_name ${_demo} NAME_WE)
        add_test(NAME demo_${_name} COMMAND cgarods run ${_name} --seconds 0.1)
        set_tests_properties(demo_${_name} PROPERTIES LABELS render)
        file(READ ${_demo} _text)
        if(NOT TARGET cgarods_fcl AND _text MATCHES "\"obstacles\"")
            set_tests_properties(demo_${_name} PROPERTIES DISABLED TRUE)  # needs the FCL back-end
        endif()
    endforeach()
endif()

# ---- parallel_tests: tests/parallel/*.cpp (label parallel): rods on many threads ------------

if(TARGET cgarods_scene)
    cgarods_test_suite(parallel_tests parallel cgarods_scene parallel)
    target_compile_definitions(parallel_tests PRIVATE CGAROD_DEMO_DIR="${PROJECT_SOURCE_DIR}/demos/scenes")
    target_include_directories(parallel_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # scene_hash.h
endif()

# ---- golden_tests: tests/golden/*.cpp (label golden): two demos hashed bit for bit, so that a
# restructuring shows it changed nothing -----------------------------------------------------

if(TARGET cgarods_scene)
    cgarods_test_suite(golden_tests golden cgarods_scene golden)
    target_compile_definitions(golden_tests PRIVATE CGAROD_DEMO_DIR="${PROJECT_SOURCE_DIR}/demos/scenes")
    target_include_directories(golden_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # scene_hash.h
endif()

# ---- contact_tests: tests/contact/*.cpp (label contact): contacts that hold, measured from the
# geometry (cgarods/bullet/penetration.h) in the scenes users build and in every demo ---------------

if(TARGET cgarods_scene)
    cgarods_test_suite(contact_tests contact cgarods_scene contact)
    target_link_libraries(contact_tests PRIVATE cgarods_bullet_scene)  # test_mesh_features.cpp
    target_compile_definitions(contact_tests PRIVATE CGAROD_DEMO_DIR="${PROJECT_SOURCE_DIR}/demos/scenes")
    if(TARGET cgarods_fcl)
        target_compile_definitions(contact_tests PRIVATE CGAROD_CONTACT_WITH_FCL)
    endif()
endif()

# ---- stress_tests: tests/stress/*.cpp (label stress): the stress suite's short variant ------

if(TARGET cgarods_stress_cases)
    cgarods_test_suite(stress_tests stress cgarods_stress_cases stress)
endif()

# ---- What each label's tests run (cgarods_test_programs) -------------------------------------

add_custom_target(cgarods_tests)
foreach(_label cga plugin fem warping cosserat bullet fcl render parallel stress contact golden)
    get_property(_programs GLOBAL PROPERTY CGAROD_TEST_PROGRAMS_${_label})
    add_custom_target(cgarods_tests_${_label})
    if(_programs)
        add_dependencies(cgarods_tests_${_label} ${_programs})
    endif()
    add_dependencies(cgarods_tests cgarods_tests_${_label})
endforeach()

# ---- Packaging tests (label build) ------------------------------------------------------------
#
# They install this build tree and build small projects against the installed package, so they
# need the build to be complete (tools/test.sh runs ctest after the build) and only make sense
# when cgarods is the top-level project (as a subproject the install would be the parent's).
#
# Fixtures order them: install_clean -> install_tree -> {install_consumer, abi_precision_*}.
# The sub-builds use this build's generator, make program, compiler and configuration.

if(NOT PROJECT_IS_TOP_LEVEL)
    return()
endif()

set(_prefix "${PROJECT_BINARY_DIR}/install-test")
set(_work "${CMAKE_CURRENT_BINARY_DIR}/package-tests")

set(_sub_build_args
    --build-generator "${CMAKE_GENERATOR}"
    --build-makeprogram "${CMAKE_MAKE_PROGRAM}"
    --build-config $<CONFIG>)
if(CMAKE_GENERATOR_PLATFORM)
    list(APPEND _sub_build_args --build-generator-platform "${CMAKE_GENERATOR_PLATFORM}")
endif()
if(CMAKE_GENERATOR_TOOLSET)
    list(APPEND _sub_build_args --build-generator-toolset "${CMAKE_GENERATOR_TOOLSET}")
endif()
set(_sub_options
    -DCMAKE_BUILD_TYPE=$<CONFIG>
    -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DCMAKE_PREFIX_PATH=${_prefix}
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)

# Start from an empty prefix, so files removed from the project do not linger in the test.
add_test(NAME install_clean
    COMMAND ${CMAKE_COMMAND} -E rm -rf "${_prefix}" "${_work}")
add_test(NAME install_tree
    COMMAND ${CMAKE_COMMAND} --install "${PROJECT_BINARY_DIR}" --prefix "${_prefix}" --config $<CONFIG>)
set_tests_properties(install_clean PROPERTIES LABELS build FIXTURES_SETUP cgarods_install_clean)
set_tests_properties(install_tree PROPERTIES LABELS build
    FIXTURES_REQUIRED cgarods_install_clean FIXTURES_SETUP cgarods_installed)

# A plain find_package(cgarods) project: needs nothing but CMAKE_PREFIX_PATH.
add_test(NAME install_consumer
    COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
        "${CMAKE_CURRENT_SOURCE_DIR}/consumer" "${_work}/consumer"
        ${_sub_build_args}
        --build-options ${_sub_options} -DCGAROD_EXPECTED_PREFIX=${_prefix}
        --test-command cgarods_consumer)
set_tests_properties(install_consumer PROPERTIES LABELS build
    FIXTURES_REQUIRED cgarods_installed TIMEOUT 600)

# The layers: the FCL back-end and the rod core bring no Bullet (their interface link libraries
# walked), and the back-end works with the rod core alone (built without Bullet, run).
if(CGAROD_HAVE_FCL)
    add_test(NAME install_fcl_without_bullet
        COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
            "${CMAKE_CURRENT_SOURCE_DIR}/fcl_only" "${_work}/fcl_only"
            ${_sub_build_args}
            --build-options ${_sub_options}
            --test-command cgarods_fcl_only)
    set_tests_properties(install_fcl_without_bullet PROPERTIES LABELS build
        FIXTURES_REQUIRED cgarods_installed TIMEOUT 600)
endif()

# The embedding example of README.md, cut out of the README, built and run.
add_test(NAME readme_example
    COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
        "${CMAKE_CURRENT_SOURCE_DIR}/readme_example" "${_work}/readme_example"
        ${_sub_build_args}
        --build-options ${_sub_options} -DCGAROD_README=${PROJECT_SOURCE_DIR}/README.md
        --test-command readme_example)
set_tests_properties(readme_example PROPERTIES LABELS build
    FIXTURES_REQUIRED cgarods_installed TIMEOUT 600)

# Precision ABI guard (see plugin/bullet/include/cgarods/bullet/config.h). The same consumer is built twice
# against the installed package with the package's BT_USE_DOUBLE_PRECISION stripped and then set
# explicitly: with the plugin's precision it must link and run (control), with the other one
# the link must fail on the plugin's inline ABI namespace.
if(CGAROD_BULLET_DOUBLE)
    set(_other_precision OFF)
    set(_other_namespace bt_f32)
else()
    set(_other_precision ON)
    set(_other_namespace bt_f64)
endif()

add_test(NAME abi_precision_match
    COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
        "${CMAKE_CURRENT_SOURCE_DIR}/plugin/abi_check" "${_work}/abi_match"
        ${_sub_build_args}
        --build-options ${_sub_options} -DABI_CHECK_DOUBLE=${CGAROD_BULLET_DOUBLE}
        --test-command cgarods_abi_check)
set_tests_properties(abi_precision_match PROPERTIES LABELS build
    FIXTURES_REQUIRED cgarods_installed TIMEOUT 600)

add_test(NAME abi_precision_mismatch
    COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
        "${CMAKE_CURRENT_SOURCE_DIR}/plugin/abi_check" "${_work}/abi_mismatch"
        ${_sub_build_args}
        --build-options ${_sub_options} -DABI_CHECK_DOUBLE=${_other_precision}
        --test-command cgarods_abi_check)
# Passes only on the linker's complaint (GNU ld / gold: "undefined reference to", lld:
# "undefined symbol:") about the other ABI namespace. The exit code is ignored, so a link
# that succeeds (no message) or fails for another reason fails the test.
set_tests_properties(abi_precision_mismatch PROPERTIES LABELS build
    FIXTURES_REQUIRED cgarods_installed TIMEOUT 600
    PASS_REGULAR_EXPRESSION "(undefined reference to|undefined symbol:) [^ ]*cgarods::${_other_namespace}::version\\(\\)")
