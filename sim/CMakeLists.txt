# sim: everything that knows about scenarios, files and the command line.
#   io -> core ; sky -> io, optics ; scene -> optics, detector ; render -> scene ;
#   experiments -> render, analysis, io ; study -> experiments ; cli -> all
foreach(_m io sky scene render experiments study cli)
  add_subdirectory(${_m})
endforeach()
