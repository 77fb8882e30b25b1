// The OBJ and COLLADA writers (export/obj.hpp, export/collada.hpp) on a small hand-made model:
// their axes, texture coordinates, lines, groups and texture files, read back as text and with
// OpenSceneGraph; and the meshes they refuse.
#include <gtest/gtest.h>

#include "core/diagnostics.hpp"
#include "export/collada.hpp"
#include "export/obj.hpp"
#include "osg/osg_scene.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace tg;

namespace {

// A textured 10 m x 20 m terrain square at height 5 (east 0..10, north 0..20) and a line.
Model square() {
  Model m;
  Mesh t;
  t.name = "ground";
  t.role = MeshRole::Terrain;
  t.positions = {0, 0, 5, 10, 0, 5, 10, 20, 5, 0, 20, 5};
  t.normals = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
  t.uvs = {0, 1, 1, 1, 1, 0, 0, 0};  // v = 0 at the image top (north)
  t.indices = {0, 1, 2, 0, 2, 3};
  auto img = std::make_shared<Image>();
  img->grid.width = img->grid.height = 2;
  img->channels = 3;
  img->pixels = std::vector<std::uint8_t>(12, 200);
  t.texture = img;
  m.meshes.push_back(t);
  Mesh road;
  road.name = "track";
  road.role = MeshRole::Roads;
  road.positions = {1, 1, 6, 9, 19, 6};
  road.lines = {0, 1};
  m.meshes.push_back(road);
  return m;
}

}  // namespace

TEST(ObjWriter, WritesYUpTextureCoordinatesFlippedGroupsAndLines) {
  const fs::path dir = test::scratchDir("obj_writer");
  const ObjReport r = writeObj(square(), dir / "sq.obj");
  EXPECT_EQ(r.triangles, 2u);
  EXPECT_EQ(r.lines, 1u);
  ASSERT_EQ(r.textures.size(), 1u);
  EXPECT_EQ(r.textures[0].path.filename(), "sq_ground.png");
  const std::string obj = test::readFile(dir / "sq.obj");
  EXPECT_NE(obj.find("\nv 10 5 -20\n"), std::string::npos) << "east 10, north 20, up 5 -> x 10, y 5, z -20";
  EXPECT_NE(obj.find("\nvt 1 0\n"), std::string::npos) << "uv (1, 1) -> vt (1, 0)";
  EXPECT_NE(obj.find("\nvn 0 1 0\n"), std::string::npos);
  EXPECT_NE(obj.find("\nf 1/1/1 2/2/2 3/3/3\n"), std::string::npos);
  EXPECT_NE(obj.find("\no roads\ng track\nusemtl track\nv 1 6 -1\nv 9 6 -19\nl 5 6\n"), std::string::npos) << obj;
  const std::string mtl = test::readFile(dir / "sq.mtl");
  EXPECT_NE(mtl.find("newmtl ground"), std::string::npos);
  EXPECT_NE(mtl.find("map_Kd sq_ground.png"), std::string::npos);
  // OSG's reader turns y-up into its z-up: the box is east, north, up again
  const OsgSceneSummary s = readOsgScene(dir / "sq.obj");
  EXPECT_EQ(s.triangles, 2u);
  EXPECT_NEAR(s.box[0], 0, 1e-6);
  EXPECT_NEAR(s.box[3], 10, 1e-6);
  EXPECT_NEAR(s.box[1], 0, 1e-6);
  EXPECT_NEAR(s.box[4], 20, 1e-6);
  EXPECT_NEAR(s.box[2], 5, 1e-6);
  EXPECT_NEAR(s.box[5], 6, 1e-6);
  EXPECT_EQ(s.texturesLoaded, 1u);
}

TEST(ColladaWriter, WritesZUpNodesByRoleTextureAndLines) {
  const fs::path dir = test::scratchDir("collada_writer");
  ColladaOptions o;
  o.textures.format = "jpeg";
  const ColladaReport r = writeCollada(square(), dir / "sq.dae", o);
  EXPECT_EQ(r.triangles, 2u);
  ASSERT_EQ(r.textures.size(), 1u);
  EXPECT_EQ(r.textures[0].path.filename(), "sq_ground.jpg");
  const std::string dae = test::readFile(dir / "sq.dae");
  EXPECT_NE(dae.find("<up_axis>Z_UP</up_axis>"), std::string::npos);
  EXPECT_NE(dae.find("<init_from>sq_ground.jpg</init_from>"), std::string::npos);
  EXPECT_NE(dae.find("<float_array id=\"geometry0-uvs-array\" count=\"8\">0 0 1 0 1 1 0 1</float_array>"), std::string::npos)
      << "t = 1 - v";
  EXPECT_NE(dae.find("<lines material=\"material\" count=\"1\">"), std::string::npos);
  EXPECT_NE(dae.find("<node id=\"terrain\" name=\"terrain\""), std::string::npos);
  EXPECT_NE(dae.find("<node id=\"roads\" name=\"roads\""), std::string::npos);
  const OsgSceneSummary s = readOsgScene(dir / "sq.dae");
  EXPECT_EQ(s.triangles, 2u);
  EXPECT_NEAR(s.box[4], 20, 1e-6);
  EXPECT_NEAR(s.box[5], 6, 1e-6);
  EXPECT_EQ(s.texturesLoaded, 1u);
  EXPECT_NE(std::find(s.names.begin(), s.names.end(), "ground"), s.names.end());
}

TEST(ModelWriters, RefuseWhatTheyCannotWriteAndLeaveNoFile) {
  const fs::path dir = test::scratchDir("model_writers_refuse");
  EXPECT_THROW(writeObj(Model{}, dir / "empty.obj"), Error);
  Model bad = square();
  bad.meshes[0].indices.push_back(0);
  bad.meshes[0].indices.push_back(1);
  bad.meshes[0].indices.push_back(9);  // out of range
  try {
    writeCollada(bad, dir / "bad.dae");
    FAIL() << "an out-of-range index was written";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("mesh 'ground'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(writeOpenFlight(bad, dir / "bad.flt", {}), Error);
  EXPECT_FALSE(fs::exists(dir / "bad.dae"));
  EXPECT_FALSE(fs::exists(dir / "bad.flt"));
  EXPECT_FALSE(fs::exists(dir / "empty.obj"));
}
