# EMVA 1288 detector chain: pixel response, dark signal, noise, full well, ADC.
starsim_add_module(detector
  SOURCES src/sensor.cpp src/pixel_response.cpp src/dark.cpp src/noise.cpp src/full_well.cpp
          src/adc.cpp src/sampling.cpp src/counter_batch.cpp src/detector.cpp
  PUBLIC_DEPS starsim::core starsim::optics TBB::tbb)
# The batched AVX-512 paths must round exactly like the scalar ones: no FMA contraction.
target_compile_options(starsim_detector PRIVATE -ffp-contract=off)
