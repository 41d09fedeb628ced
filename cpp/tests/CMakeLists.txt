# C++ unit tests, one executable: every test_*.cpp here links into it.
file(GLOB CONTOURLAB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(contourlab_tests ${CONTOURLAB_TEST_SOURCES})
target_link_libraries(contourlab_tests PRIVATE contourlab::core)
add_test(NAME contourlab_tests COMMAND contourlab_tests)
