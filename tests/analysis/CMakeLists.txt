file(GLOB _centroid_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_centroid*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/test_segment*.cpp)
file(GLOB _comp_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_compensation*.cpp)
if(_centroid_tests)
  starsim_add_test(test_analysis SOURCES ${_centroid_tests} LIBS starsim::analysis)
endif()
if(_comp_tests)
  starsim_add_test(test_compensation SOURCES ${_comp_tests} LIBS starsim::analysis)
endif()
