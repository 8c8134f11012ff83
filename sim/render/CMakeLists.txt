starsim_add_module(render SOURCES src/scene.cpp src/render_job.cpp
  PUBLIC_DEPS starsim::scene starsim::io TBB::tbb)
