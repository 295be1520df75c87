# Thin pybind11 module: numpy in and out, no model logic. Named `halfjoint`; the Blender
# add-on package has another name so both can sit on sys.path.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 CONFIG REQUIRED)

file(GLOB HALFJOINT_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# NO_EXTRAS: no link-time optimization (it only slowed the build on 2 cores; the core,
# where the time goes, is an ordinary static library) and no stripping.
pybind11_add_module(halfjoint_python MODULE NO_EXTRAS ${HALFJOINT_BINDING_SOURCES})
set_target_properties(halfjoint_python PROPERTIES
  OUTPUT_NAME halfjoint
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(halfjoint_python PRIVATE halfjoint_core)
# halfjoint.__version__: the project version (read from the add-on's manifest).
target_compile_definitions(halfjoint_python PRIVATE HALFJOINT_VERSION="${PROJECT_VERSION}")
