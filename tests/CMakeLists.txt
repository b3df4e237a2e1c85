# Boost.Test executables, one per theme, registered with ctest.
function(dem_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE dem_engine Boost::unit_test_framework)
  target_compile_definitions(${name} PRIVATE BOOST_TEST_DYN_LINK)
  add_test(NAME ${name} COMMAND ${name})
endfunction()
dem_test(test_laws)
