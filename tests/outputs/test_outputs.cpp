// The output registry (issue 9): a format is one declaration and one registry entry, and then it
// is validated, documented, in the JSON Schema and dispatched by App::build without the CLI
// knowing its name. And what the formats read instead of searching the graph: the terrain recipe
// and the history a model carries, with the recipe a terrain-only model declares before it runs.
#include <gtest/gtest.h>

#include <fstream>

#include "cli/app.hpp"
#include "io/sources.hpp"
#include "scene/schema.hpp"
#include "support/support.hpp"
#include "synth/region.hpp"

namespace fs = std::filesystem;
using namespace tg;
using nlohmann::json;

namespace {

const fs::path& region() {
  static const fs::path dir = [] {
    const fs::path d = test::scratchDir("outputs_region");
    RegionOptions o;
    o.width = o.height = 300;
    o.resolution = 2;
    o.ortho = true;
    o.orthoResolution = 2;
    o.lasDensity = 0;
    generateRegion(o, d);
    return d;
  }();
  return dir;
}

// A description of the synthetic region: terrain, buildings, optional steps, flattening.
fs::path description(const std::string& name, const json& build, const json& outputs) {
  const fs::path dir = test::scratchDir("outputs_" + name);
  const json d = {
      {"Sources",
       {{{"id", "Dem"}, {"type", "localAccess"}, {"path", (region() / "dem.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}},
        {{"id", "Footprints"}, {"type", "localAccess"}, {"path", (region() / "buildings.gpkg").string()}, {"format", "GPKG"}, {"crs", "EPSG:3946"}},
        {{"id", "Ortho"}, {"type", "localAccess"}, {"path", (region() / "ortho.tif").string()}, {"format", "GTiff"}, {"crs", "EPSG:3946"}}}},
      {"Populate",
       {{{"source", "Dem"}, {"id", "LoadedHeightMap"}}, {{"source", "Footprints"}, {"id", "LoadedBuildings"}}, {{"source", "Ortho"}, {"id", "Image"}}}},
      {"Build", build},
      {"Outputs", outputs}};
  const fs::path p = dir / (name + ".json");
  std::ofstream(p) << d.dump(2);
  return p;
}

const json kTerrain = {{"operation", "HeightMapToMesh"}, {"input", "LoadedHeightMap"}, {"id", "TerrainMesh"}, {"args", {{"mode", "adaptive"}}}};
const json kBuildings = {{"operation", "addBuildingsToMesh"}, {"input", "TerrainMesh"}, {"id", "WithBuildings"}, {"args", {{"features", "LoadedBuildings"}}}};

// A format that writes the triangle count of its one model and a constraint, as text.
OutputFormatDef countFormat() {
  OutputSignature s;
  s.format = "TRIANGLECOUNT";
  s.aliases = {"tricount"};
  s.description = "the triangle count of a model, as text (a test format)";
  s.extensions = {".txt"};
  s.constraints = {option("offset", OptionType::Integer, "added to the count").def(0).range(0.0, 1000.0)};
  return {s, [](const OutputContext& c) {
            const auto model = std::get<std::shared_ptr<const Model>>(c.eval.get(c.decl.data.at(0)));
            OutputReport rep;
            rep.file = c.file;
            rep.format = c.signature.format;
            rep.triangles = model->triangleCount();
            fs::create_directories(c.file.parent_path());
            std::ofstream(c.file) << model->triangleCount() + static_cast<std::size_t>(c.constraints.integer("offset")) << "\n";
            return rep;
          }};
}

struct Evaluated {
  App app;
  Scene scene;
  std::unique_ptr<DataGraph> graph;
  std::unique_ptr<Evaluator> eval;
  Diagnostics diags;
};

std::unique_ptr<Evaluated> evaluate(const fs::path& file) {
  auto e = std::make_unique<Evaluated>();
  e->scene = e->app.check(file, {}, e->diags);
  EXPECT_FALSE(e->diags.hasErrors()) << e->diags.items().front().format();
  e->graph = std::make_unique<DataGraph>(DataGraph::fromScene(e->scene, e->app.catalog()));
  e->eval = std::make_unique<Evaluator>(*e->graph, e->app.operations(),
                                        [](const AcquisitionDecl& a, const SourceDecl& s) { return acquire(a, s, RemoteOptions{}); });
  return e;
}

std::shared_ptr<const Model> model(Evaluated& e, const std::string& id) {
  return std::get<std::shared_ptr<const Model>>(e.eval->get(id));
}

std::vector<ModelStep::Kind> kinds(const Model& m) {
  std::vector<ModelStep::Kind> k;
  for (const auto& s : m.steps) k.push_back(s.kind);
  return k;
}

}  // namespace

TEST(OutputRegistry, EveryBuiltInFormatIsInTheCatalogAndTheDocs) {
  App app;
  ASSERT_EQ(app.outputs().all().size(), app.catalog().outputs.size());
  const std::string docs = app.operationsMarkdown();
  const json schema = sceneSchema(app.catalog());
  for (const auto& d : app.outputs().all()) {
    EXPECT_EQ(app.catalog().findOutput(d.signature.format), &app.catalog().outputs[static_cast<std::size_t>(&d - app.outputs().all().data())]);
    EXPECT_NE(docs.find("# Output " + d.signature.format), std::string::npos) << d.signature.format;
    EXPECT_NE(schema.dump().find("\"" + d.signature.format + "\""), std::string::npos) << d.signature.format;
    for (const auto& a : d.signature.aliases) EXPECT_EQ(app.outputs().find(app.catalog().findOutput(a)->format), &d) << a;
  }
  EXPECT_EQ(app.outputs().find("NOSUCHFORMAT"), nullptr);
}

TEST(OutputRegistry, ANewFormatIsOneEntry) {
  App app;
  app.addOutputFormat(countFormat());
  EXPECT_NE(app.operationsMarkdown().find("# Output TRIANGLECOUNT"), std::string::npos);
  EXPECT_NE(sceneSchema(app.catalog()).dump().find("TRIANGLECOUNT"), std::string::npos);
  // validated from its declaration: an unknown constraint is an error with a "did you mean"
  {
    const fs::path bad = description("count_bad", json::array({kTerrain}),
                                     json::array({{{"format", "tricount"}, {"data", {"TerrainMesh"}}, {"file", "n.txt"}, {"constraints", {{"ofset", 3}}}}}));
    Diagnostics d;
    app.check(bad, {}, d);
    ASSERT_TRUE(d.hasErrors());
    EXPECT_EQ(d.items().front().pointer, "/Outputs/0/constraints/ofset") << d.items().front().format();
    EXPECT_NE(d.items().front().format().find("did you mean 'offset'"), std::string::npos) << d.items().front().format();
  }
  // dispatched by App::build, by its alias, with its constraint
  const fs::path good = description("count_good", json::array({kTerrain}),
                                    json::array({{{"format", "tricount"}, {"data", {"TerrainMesh"}}, {"file", "n.txt"}, {"constraints", {{"offset", 3}}}}}));
  Diagnostics d;
  const auto report = app.build(good, good.parent_path() / "out", {}, d);
  ASSERT_EQ(report.outputs.size(), 1u);
  EXPECT_EQ(report.outputs[0].format, "TRIANGLECOUNT");
  ASSERT_GT(report.outputs[0].triangles, 0u);
  std::size_t written = 0;
  std::ifstream(good.parent_path() / "out" / "n.txt") >> written;
  EXPECT_EQ(written, report.outputs[0].triangles + 3);
}

TEST(TerrainRecipe, TheMeshedModelCarriesItsSourceSettingsAndStep) {
  auto e = evaluate(description("recipe", json::array({kTerrain, kBuildings}),
                                json::array({{{"format", "GLTF"}, {"data", {"WithBuildings"}}, {"file", "b.glb"}}})));
  // declared before anything runs: the terrain-only model's recipe, defaults applied once
  const auto planned = e->eval->plannedTerrain("TerrainMesh");
  ASSERT_TRUE(planned);
  EXPECT_EQ(planned->source, "LoadedHeightMap");
  EXPECT_EQ(planned->settings.mode, "adaptive");
  EXPECT_EQ(planned->settings.maxError, kDefaultTerrainMaxError);  // neither max_error nor max_triangles given
  EXPECT_FALSE(e->eval->plannedTerrain("WithBuildings")) << "only a terrain-only model has a declared recipe";
  EXPECT_TRUE(e->eval->timings().empty()) << "planning evaluated something";

  const auto terrain = model(*e, "TerrainMesh");
  EXPECT_EQ(terrain->terrain.source, "LoadedHeightMap");
  EXPECT_EQ(terrain->terrain.settings.mode, planned->settings.mode);
  EXPECT_EQ(terrain->terrain.settings.maxError, planned->settings.maxError);
  EXPECT_EQ(terrain->terrain.settings.name, "TerrainMesh");
  EXPECT_GT(terrain->terrain.maxError, 0.0);
  EXPECT_LE(terrain->terrain.maxError, kDefaultTerrainMaxError + 1e-9) << "measured above its own bound";
  ASSERT_EQ(terrain->steps.size(), 1u);
  EXPECT_EQ(terrain->steps[0].kind, ModelStep::Kind::Meshed);
  EXPECT_EQ(terrain->steps[0].id, "TerrainMesh");

  const auto buildings = model(*e, "WithBuildings");
  EXPECT_EQ(kinds(*buildings), (std::vector<ModelStep::Kind>{ModelStep::Kind::Meshed, ModelStep::Kind::Buildings}));
  EXPECT_EQ(buildings->steps[1].id, "WithBuildings");
  EXPECT_EQ(buildings->terrain.source, "LoadedHeightMap") << "the recipe travels with the model";
}

TEST(TerrainRecipe, FlatteningReadsTheHistoryAndRecordsWhatItDidNotReapply) {
  const json textured = {{"operation", "textureMesh"}, {"input", "WithBuildings"}, {"id", "Textured"}, {"args", {{"image", {"Image"}}}}};
  const json flatten = {{"operation", "flattenTerrain"}, {"input", "Textured"}, {"id", "Flat"}};
  auto e = evaluate(description("history", json::array({kTerrain, kBuildings, textured, flatten}),
                                json::array({{{"format", "GLTF"}, {"data", {"Flat"}}, {"file", "f.glb"}}})));
  EXPECT_EQ(kinds(*model(*e, "Textured")),
            (std::vector<ModelStep::Kind>{ModelStep::Kind::Meshed, ModelStep::Kind::Buildings, ModelStep::Kind::Texture}));
  const auto flat = model(*e, "Flat");
  // the texture step came after the buildings: flattening re-derives from them and drops it, saying so
  EXPECT_EQ(kinds(*flat), (std::vector<ModelStep::Kind>{ModelStep::Kind::Meshed, ModelStep::Kind::Buildings, ModelStep::Kind::Flattened}));
  bool warned = false;
  for (const auto& d : e->eval->diagnostics().items())
    warned = warned || d.message.find("the step making 'Textured' (textureMesh) is not re-applied") != std::string::npos;
  EXPECT_TRUE(warned);
  for (const Mesh& m : flat->meshes) EXPECT_FALSE(m.texture) << m.name;
  // the recipe: the same source and settings, the changed ground beside them
  EXPECT_EQ(flat->terrain.source, "LoadedHeightMap");
  EXPECT_EQ(flat->terrain.settings.mode, "adaptive");
  EXPECT_EQ(flat->terrain.settings.name, "Flat");
  ASSERT_TRUE(flat->terrain.raster);
  const auto dem = std::get<std::shared_ptr<const ElevationRaster>>(e->eval->get("LoadedHeightMap"));
  EXPECT_EQ(flat->terrain.raster->grid.width, dem->grid.width);
  EXPECT_EQ(flat->terrain.raster->grid.height, dem->grid.height);
}

TEST(TerrainRecipe, AModelWithoutTerrainStepsIsRefusedByFlattening) {
  // flattenTerrain on the terrain alone: no buildings step in its history
  const json flatten = {{"operation", "flattenTerrain"}, {"input", "TerrainMesh"}, {"id", "Flat"}};
  auto e = evaluate(description("nobuildings", json::array({kTerrain, flatten}),
                                json::array({{{"format", "GLTF"}, {"data", {"Flat"}}, {"file", "f.glb"}}})));
  try {
    (void)e->eval->get("Flat");
    FAIL() << "flattenTerrain accepted a terrain without buildings";
  } catch (const Error& err) {
    const std::string msg = err.what();
    EXPECT_NE(msg.find("'TerrainMesh' was made by HeightMapToMesh, from 'LoadedHeightMap'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("with no addBuildingsToMesh in its lineage"), std::string::npos) << msg;
  }
}
