# OpenFlight through OpenSceneGraph, and its read-back for the tests (Debian libopenscenegraph-dev 3.6.5): OSG headers
# only here, included as SYSTEM headers (their old-style casts and shadowing are not ours).
find_package(OpenSceneGraph 3.6 REQUIRED COMPONENTS osgDB)
tg_library(tg_osg
  SOURCES osg_scene.cpp
  PUBLIC_DEPS tg_export
  PRIVATE_DEPS ${OPENSCENEGRAPH_LIBRARIES})
target_include_directories(tg_osg SYSTEM PRIVATE ${OPENSCENEGRAPH_INCLUDE_DIRS})
