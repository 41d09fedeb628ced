add_executable(contourlab_tests test_main.cpp)
target_link_libraries(contourlab_tests PRIVATE contourlab::core)
add_test(NAME contourlab_tests COMMAND contourlab_tests)
