# sim: everything that knows about scenarios, files and the command line.
#   io -> core ; sky -> io, optics ; scene -> optics, detector ; render -> scene ;
#   starmap -> render, sky ; experiments -> render, analysis, io ; study -> experiments ;
#   attitude -> starmap, experiments ; calibrate -> study, experiments ; cli -> all
foreach(_m io sky scene render starmap experiments study attitude calibrate cli)
  add_subdirectory(${_m})
endforeach()
