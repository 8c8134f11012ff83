# One Catch2 (v2) executable per module; each TEST_CASE is its own ctest test.
add_library(starsim_catch_main STATIC catch_main.cpp)
target_link_libraries(starsim_catch_main PUBLIC Catch2::Catch2)

# starsim_add_test(NAME SOURCES a.cpp b.cpp LIBS starsim::optics ...)
function(starsim_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE starsim_catch_main ${T_LIBS})
  target_compile_definitions(${name} PRIVATE
    STARSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" STARSIM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # --warn NoTests: a ctest entry that matches no Catch2 case fails instead of
  # passing silently (a ';' in a test name once split it into two such entries).
  catch_discover_tests(${name} TEST_PREFIX "${name}: " EXTRA_ARGS --warn NoTests PROPERTIES TIMEOUT 600)
endfunction()

foreach(_m core optics detector io analysis sim sky starmap experiments study calibrate)
  add_subdirectory(${_m})
endforeach()

# The command line on real processes (Debian's /usr/bin/python3 drives it):
# the corpus of bad inputs, and the output-folder guarantees (SIGKILL, lock,
# signals, reproducibility, progress, write errors, --force).
if(STARSIM_SANITIZE)
  set(_limit 10)  # sanitizer start-up and checks: the 1 s limit applies to the Release build
  set(_rlimit --skip-rlimit)  # ASan reserves terabytes of address space: no `ulimit -v` cases
else()
  set(_limit 1)
  set(_rlimit)
endif()
add_test(NAME "cli: bad inputs exit 2 with one line naming file and key, write nothing, within ${_limit} s of CPU"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_inputs.py $<TARGET_FILE:starsim_cli>
                 ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_inputs.toml ${CMAKE_CURRENT_BINARY_DIR}/cli-work/bad
                 --time-limit ${_limit} ${_rlimit})
foreach(_t kill lock signals reproducible progress write-error force)
  add_test(NAME "cli: output folders: ${_t}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/output_folders.py $<TARGET_FILE:starsim_cli>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli-work/${_t} ${_t})
  set_tests_properties("cli: output folders: ${_t}" PROPERTIES TIMEOUT 900)
endforeach()

# Hardening II (issue 23): a failing task never crashes a study, outputs never
# replace inputs, run folders record how to reproduce them, long names, readers.
set(_hardening_cases task_fault inputs record names readers)
if(NOT STARSIM_SANITIZE)
  list(APPEND _hardening_cases plots)  # ASan reserves terabytes of address space: no `ulimit -v`
endif()
foreach(_t ${_hardening_cases})
  add_test(NAME "cli: hardening: ${_t}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/hardening_checks.py $<TARGET_FILE:starsim_cli>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-work/hardening-${_t} ${_t})
  set_tests_properties("cli: hardening: ${_t}" PROPERTIES TIMEOUT 900)
endforeach()

# `starsim sweep`: reproducible folders, SIGKILL + --resume, SIGINT, every
# built-in study, progress.
foreach(_t reproducible resume interrupt studies progress heatmaps)
  add_test(NAME "cli: sweep: ${_t}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/sweep_checks.py $<TARGET_FILE:starsim_cli>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-work/sweep-${_t} ${_t})
  set_tests_properties("cli: sweep: ${_t}" PROPERTIES TIMEOUT 1200)
endforeach()

# `starsim regress`: perturbations flagged, reruns with other seeds pass,
# --update round trip, JUnit XML, the lab example, requirements. The sanitizer
# build skips the cases that rerun the whole Table 1 study or the field grid several times.
if(STARSIM_SANITIZE)
  set(_regress_cases update junit lab require)
else()
  set(_regress_cases perturb reruns fieldgrid update junit lab require)
endif()
foreach(_t ${_regress_cases})
  add_test(NAME "cli: regress: ${_t}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/regress_checks.py $<TARGET_FILE:starsim_cli>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-work/regress-${_t} ${_t})
  set_tests_properties("cli: regress: ${_t}" PROPERTIES TIMEOUT 900)
endforeach()

# Shards and merge (`--shard K/N`, `starsim merge`) and the `--slurm` scripts,
# without a cluster. The sanitizer build skips the case that reruns regress studies.
if(STARSIM_SANITIZE)
  set(_shard_cases merge_sweep kill_resume refusals slurm_scripts)
else()
  set(_shard_cases merge_sweep merge_regress kill_resume refusals slurm_scripts)
endif()
foreach(_t ${_shard_cases})
  add_test(NAME "cli: shards: ${_t}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/shard_checks.py $<TARGET_FILE:starsim_cli>
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/cli-work/shard-${_t} ${_t})
  set_tests_properties("cli: shards: ${_t}" PROPERTIES TIMEOUT 900)
endforeach()

# A sweep as a Slurm job array on a real single-node Slurm (scripts/slurm-local.sh),
# started and stopped by the test; the cleanup fixture stops it also after a
# timeout. Fails (one line) when Slurm cannot start. Release build only.
if(NOT STARSIM_SANITIZE)
  set(_slurm_work ${CMAKE_CURRENT_BINARY_DIR}/cli-work/slurm)
  set(_slurm_test "slurm: a sweep as a 4-task job array plus merge equals the local run, also with a task killed and requeued")
  add_test(NAME "${_slurm_test}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/slurm_checks.py $<TARGET_FILE:starsim_cli>
                   ${PROJECT_SOURCE_DIR} ${_slurm_work})
  set_tests_properties("${_slurm_test}" PROPERTIES TIMEOUT 1200 SKIP_RETURN_CODE 77 FIXTURES_REQUIRED slurm_cluster)
  add_test(NAME "slurm: the test cluster is stopped"
           COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/slurm-local.sh stop ${_slurm_work}-cluster)
  set_tests_properties("slurm: the test cluster is stopped" PROPERTIES FIXTURES_CLEANUP slurm_cluster)
endif()

# The project's regression suite (scenarios/regress/): one test per study,
# exit 3 and the table of departures on a regression. Release build only: the
# sanitizer build runs the same code through the checks above.
if(NOT STARSIM_SANITIZE)
  file(GLOB _studies CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenarios/regress/*.toml)
  foreach(_s ${_studies})
    if(_s MATCHES "\\.baseline\\.toml$")
      continue()
    endif()
    get_filename_component(_n ${_s} NAME_WE)
    add_test(NAME "regress: ${_n} holds its baseline" COMMAND $<TARGET_FILE:starsim_cli> regress ${_s}
             WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties("regress: ${_n} holds its baseline" PROPERTIES TIMEOUT 300)
  endforeach()
endif()

# `starsim starmap`: the FITS WCS against astropy.wcs, reproducible folders, quick-looks and regions.
foreach(_t wcs reproducible outputs)
  add_test(NAME "cli: starmap: ${_t}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/starmap_checks.py $<TARGET_FILE:starsim_cli>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli-work/starmap-${_t} ${_t})
  set_tests_properties("cli: starmap: ${_t}" PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endforeach()

# `starsim extract`: outputs, reproducible folders, the compensation model.
foreach(_t outputs reproducible model)
  add_test(NAME "cli: extract: ${_t}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/extract_checks.py $<TARGET_FILE:starsim_cli>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli-work/extract-${_t} ${_t})
  set_tests_properties("cli: extract: ${_t}" PROPERTIES TIMEOUT 300)
endforeach()

# `starsim attitude`: the Monte Carlo of attitude errors before and after compensation.
foreach(_t seed_sensor no_lens noise_only reproducible)
  add_test(NAME "cli: attitude: ${_t}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/attitude_checks.py $<TARGET_FILE:starsim_cli>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli-work/attitude-${_t} ${_t})
  set_tests_properties("cli: attitude: ${_t}" PROPERTIES TIMEOUT 600)
endforeach()

# `starsim calibrate`: outputs, the calibrated scenario in microstep, reproducible folders.
foreach(_t outputs reproducible excluded)
  add_test(NAME "cli: calibrate: ${_t}"
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/calibrate_checks.py $<TARGET_FILE:starsim_cli>
                   ${CMAKE_CURRENT_BINARY_DIR}/cli-work/calibrate-${_t} ${_t})
  set_tests_properties("cli: calibrate: ${_t}" PROPERTIES TIMEOUT 600)
endforeach()

# The analysis library against SEP (python3-sep), issue 12's oracle.
add_executable(background_map_tool analysis/background_map_tool.cpp)
target_link_libraries(background_map_tool PRIVATE starsim::analysis starsim::io)
add_test(NAME "cli: the mesh background agrees with SEP's on a star map"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/extract_oracles.py $<TARGET_FILE:starsim_cli>
                 $<TARGET_FILE:background_map_tool> ${CMAKE_CURRENT_BINARY_DIR}/cli-work/oracle-background background)
set_tests_properties("cli: the mesh background agrees with SEP's on a star map" PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
add_test(NAME "cli: starsim extract is as complete as SEP and SExtractor and as accurate or better"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/extract_oracles.py $<TARGET_FILE:starsim_cli>
                 $<TARGET_FILE:background_map_tool> ${CMAKE_CURRENT_BINARY_DIR}/cli-work/oracle-extraction extraction)
set_tests_properties("cli: starsim extract is as complete as SEP and SExtractor and as accurate or better"
                     PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
add_test(NAME "cli: starsim extract resolves close pairs as SExtractor does"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/extract_oracles.py $<TARGET_FILE:starsim_cli>
                 $<TARGET_FILE:background_map_tool> ${CMAKE_CURRENT_BINARY_DIR}/cli-work/oracle-deblending deblending)
set_tests_properties("cli: starsim extract resolves close pairs as SExtractor does" PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

add_test(NAME "cli: truth.csv loads with astropy's default reader"
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/truth_readers.py $<TARGET_FILE:starsim_cli>
                 ${CMAKE_CURRENT_BINARY_DIR}/cli-work/truth)
set_tests_properties("cli: truth.csv loads with astropy's default reader" PROPERTIES SKIP_RETURN_CODE 77)

# The Python module (pytest, python3-pytest): one ctest entry per file, on this
# build's module and command line.
if(TARGET pystarsim_core)
  foreach(_t api scenario render models experiments runtime hardening)
    add_test(NAME "python: test_${_t}"
             COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_${_t}.py)
    set_tests_properties("python: test_${_t}" PROPERTIES TIMEOUT 900
      ENVIRONMENT "PYTHONPATH=${STARSIM_PYTHON_DIR};STARSIM_CLI=$<TARGET_FILE:starsim_cli>;STARSIM_SOURCE_DIR=${PROJECT_SOURCE_DIR};MPLBACKEND=Agg")
  endforeach()
endif()

# The installed CMake package works for a downstream project (skipped in
# sanitizer builds, whose static libraries need the sanitizer runtime).
if(NOT STARSIM_SANITIZE)
  add_test(NAME consumer_package_builds
    COMMAND ${CMAKE_COMMAND} -DBIN=${PROJECT_BINARY_DIR} -DSRC=${PROJECT_SOURCE_DIR}
            -DWORK=${PROJECT_BINARY_DIR}/tests/consumer-work -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
  set_tests_properties(consumer_package_builds PROPERTIES TIMEOUT 900)
endif()
