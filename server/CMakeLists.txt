# The two parts of server/:
#   http/  the HTTP API (routes by resource, one error-to-status map), its client and the worker
#          loop: the library magbrush_server, no physics.
#   cli/   the one `magbrush` executable: one file per subcommand, each registering itself
#          (cli/command_registry.h); cli/bench/ holds the `magbrush bench ...` subcommands, part of
#          the product and never registered with CTest.
#   web/   the dashboard's CSS and JavaScript, compiled into the library (web/embed.cmake) so an
#          install serves them with no files beside the binary.
file(GLOB SERVER_HTTP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/http/*.cc)
file(GLOB SERVER_WEB_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/*.css
  ${CMAKE_CURRENT_SOURCE_DIR}/web/*.js)
set(SERVER_WEB_ASSETS ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cc)
string(REPLACE ";" "|" SERVER_WEB_INPUTS "${SERVER_WEB_FILES}")  # one argument of the command
add_custom_command(OUTPUT ${SERVER_WEB_ASSETS}
  COMMAND ${CMAKE_COMMAND} "-DINPUTS=${SERVER_WEB_INPUTS}" -DOUTPUT=${SERVER_WEB_ASSETS}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/web/embed.cmake
  DEPENDS ${SERVER_WEB_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/web/embed.cmake
  COMMENT "Embedding the dashboard's static files" VERBATIM)
add_library(magbrush_server STATIC ${SERVER_HTTP_SOURCES} ${SERVER_WEB_ASSETS})
target_include_directories(magbrush_server PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(magbrush_server PUBLIC magbrush_scene magbrush_queue magbrush_render
  PkgConfig::HTTPLIB Threads::Threads)

file(GLOB CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cc)
file(GLOB BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/bench/*.cc)
# The Slurm array script of `magbrush slurm submit` (deploy/slurm/), compiled in as its template;
# a change of the script re-runs the configure step.
set(SLURM_TEMPLATE ${CMAKE_SOURCE_DIR}/deploy/slurm/magbrush-workers.sbatch)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SLURM_TEMPLATE})
file(READ ${SLURM_TEMPLATE} MAGBRUSH_SLURM_TEMPLATE)
configure_file(cli/slurm_template.cc.in ${CMAKE_CURRENT_BINARY_DIR}/slurm_template.cc @ONLY)
add_executable(magbrush ${CLI_SOURCES} ${BENCH_SOURCES} ${CMAKE_CURRENT_BINARY_DIR}/slurm_template.cc)
target_include_directories(magbrush PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(magbrush PRIVATE magbrush_server magbrush_scene magbrush_queue magbrush_render
  magbrush_engine CLI11::CLI11)
set_target_properties(magbrush PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
