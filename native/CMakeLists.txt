# The C++ core: no Python, no Blender. One file per concern under src/.
file(GLOB HALFJOINT_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)

# The default strength table ships as a data file with its sources; it is compiled in
# so the library needs no file at run time (and the add-on can still read the CSV).
set(HALFJOINT_STRENGTH_CSV ${CMAKE_CURRENT_SOURCE_DIR}/data/strength_table.csv)
set(HALFJOINT_GENERATED ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(READ ${HALFJOINT_STRENGTH_CSV} HALFJOINT_STRENGTH_CSV_TEXT)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/strength_table_data.cpp.in
               ${HALFJOINT_GENERATED}/strength_table_data.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${HALFJOINT_STRENGTH_CSV})

add_library(halfjoint_core STATIC ${HALFJOINT_CORE_SOURCES}
                                  ${HALFJOINT_GENERATED}/strength_table_data.cpp)
target_include_directories(halfjoint_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# GLM: the geometry that feeds drawing (overlay arcs, Blender-convention transforms).
find_package(glm REQUIRED)
target_link_libraries(halfjoint_core PUBLIC Eigen3::Eigen glm::glm)
