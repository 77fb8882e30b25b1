#include <gtest/gtest.h>

#include "graph/graph.hpp"

using namespace tg;

namespace {

// The paper's section 4.1 example, steps a, b and d, as a Scene (no parsing involved).
Scene paperScene() {
  Scene s;
  s.sources = {{"SourceHeightmap", SourceDecl::Type::Local, "/data/lyon.xyz", "XYZ", "EPSG:3946", {}, {}, Json::object(), "/Sources/0", {}},
               {"SourceBuildings", SourceDecl::Type::Local, "/data/bati.shp", "Shapefile", "EPSG:3946", {}, {}, Json::object(), "/Sources/1", {}},
               {"Unused", SourceDecl::Type::Local, "/data/unused.tif", "GTiff", "", {}, {}, Json::object(), "/Sources/2", {}}};
  s.acquisitions = {{"SourceHeightmap", "LoadedHeightMap", std::array<double, 4>{0, 0, 10, 10}, "EPSG:3946", Json::object(), "/Populate/0"},
                    {"SourceBuildings", "LoadedBuildings", std::nullopt, "", Json::object(), "/Populate/1"},
                    {"Unused", "NeverRead", std::nullopt, "", Json::object(), "/Populate/2"}};
  OperationDecl a;
  a.id = "TerrainMesh"; a.operation = "HeightMapToMesh"; a.inputs = {"LoadedHeightMap"}; a.pointer = "/Build/0";
  OperationDecl b;
  b.id = "TerrainMeshWithBuildings"; b.operation = "addBuildingsToMesh"; b.inputs = {"TerrainMesh"};
  b.args = {{"features", "LoadedBuildings"}}; b.pointer = "/Build/1";
  OperationDecl d;
  d.id = "TerrainMeshFlattened"; d.operation = "flatten"; d.inputs = {"TerrainMeshWithBuildings"}; d.pointer = "/Build/1/then/0";
  d.parent = "TerrainMeshWithBuildings";
  s.operations = {a, b, d};
  s.outputs = {{"GLTF", {"TerrainMeshFlattened"}, "out.glb", Json::object(), "/Outputs/0"}};
  return s;
}

Catalog paperCatalog() {
  Catalog c;
  OperationSignature h{"HeightMapToMesh", {}, "mesh", "", {DataKind::Elevation}, DataKind::Model, {enumOption("mode", {"grid", "adaptive"}, "m").def("grid")}, {}, {}};
  OperationSignature b{"addBuildingsToMesh", {}, "buildings", "", {DataKind::Model}, DataKind::Model,
                       {option("features", OptionType::DataRef, "footprints").req().kind("features")}, {}, {}};
  OperationSignature f{"flatten", {}, "flatten", "", {DataKind::Model}, DataKind::Model, {}, {}, {}};
  c.operations = {h, b, f};
  return c;
}

}  // namespace

TEST(DataGraph, KeepsLineageSourcesAndBbox) {
  const Scene s = paperScene();
  const DataGraph g = DataGraph::fromScene(s, paperCatalog());
  const DataNode* flat = g.find("TerrainMeshFlattened");
  ASSERT_TRUE(flat);
  EXPECT_EQ(g.ancestors("TerrainMeshFlattened"),
            (std::vector<std::string>{"TerrainMeshWithBuildings", "TerrainMesh", "LoadedBuildings", "LoadedHeightMap"}));
  // Step "d" finds the buildings through the mesh that carries them (paper 4.1).
  const DataNode* withB = g.find("TerrainMeshWithBuildings");
  EXPECT_EQ(withB->parents, (std::vector<std::string>{"TerrainMesh", "LoadedBuildings"}));
  EXPECT_EQ(flat->sourceFiles.size(), 2u);
  ASSERT_TRUE(flat->bbox);
  EXPECT_EQ(flat->bbox->xmax, 10);
  EXPECT_EQ(g.find("TerrainMesh")->args["mode"], "grid");  // defaults filled
  EXPECT_EQ(g.findInLineage("TerrainMeshFlattened", DataKind::Model).value_or(""), "TerrainMeshFlattened");
  const std::string text = g.toText();
  EXPECT_NE(text.find("NeverRead"), std::string::npos);  // listed as not exported
  EXPECT_NE(g.toDot().find("\"LoadedBuildings\" -> \"TerrainMeshWithBuildings\" [style=dashed"), std::string::npos) << g.toDot();
}

TEST(Evaluator, ComputesOnlyWhatIsNeededOnceAndLocatesErrors) {
  const Scene s = paperScene();
  const DataGraph g = DataGraph::fromScene(s, paperCatalog());
  OperationRegistry reg;
  int meshRuns = 0;
  auto passModel = [&](OpContext& ctx) -> DataValue {
    if (ctx.node.operation == "HeightMapToMesh") {
      ++meshRuns;
      ctx.input<ElevationRaster>(0);
      return std::shared_ptr<const Model>(std::make_shared<Model>());
    }
    auto m = std::make_shared<Model>(*ctx.input<Model>(0));
    m->meshes.emplace_back().name = ctx.node.id;
    return std::shared_ptr<const Model>(m);
  };
  for (const auto& sig : paperCatalog().operations) reg.add({sig, passModel});
  std::vector<std::string> acquired;
  Evaluator ev(g, reg, [&](const AcquisitionDecl& a, const SourceDecl&) -> DataValue {
    acquired.push_back(a.id);
    if (a.id == "LoadedHeightMap") return std::shared_ptr<const ElevationRaster>(std::make_shared<ElevationRaster>());
    return std::shared_ptr<const FeatureSet>(std::make_shared<FeatureSet>());
  });
  const DataValue v = ev.get("TerrainMeshFlattened");
  ASSERT_EQ(kindOf(v), DataKind::Model);
  EXPECT_EQ(std::get<std::shared_ptr<const Model>>(v)->meshes.size(), 2u);
  ev.get("TerrainMeshFlattened");
  ev.get("TerrainMesh");
  EXPECT_EQ(meshRuns, 1);
  EXPECT_EQ(acquired, (std::vector<std::string>{"LoadedHeightMap", "LoadedBuildings"}));  // never "NeverRead"

  // A wrong input kind fails with the block's pointer and id.
  Scene bad = paperScene();
  bad.operations[0].inputs = {"LoadedBuildings"};
  const DataGraph g2 = DataGraph::fromScene(bad, paperCatalog());
  Evaluator ev2(g2, reg, [&](const AcquisitionDecl&, const SourceDecl&) -> DataValue {
    return std::shared_ptr<const FeatureSet>(std::make_shared<FeatureSet>());
  });
  try {
    ev2.get("TerrainMesh");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const auto& d = e.diagnostics().items().at(0);
    EXPECT_EQ(d.pointer, "/Build/0");
    EXPECT_EQ(d.id, "TerrainMesh");
    EXPECT_NE(d.message.find("feature set"), std::string::npos) << d.message;
  }
}
