#pragma once
// What the language validator needs to know about the rest of theatergen, without depending on
// it: operation and output declarations, and a way to read a source's metadata.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/data_kind.hpp"
#include "core/options.hpp"
#include "geo/extent.hpp"
#include "scene/scene.hpp"

namespace tg {

struct OperationSignature {
  std::string name;
  std::vector<std::string> aliases;      // e.g. paper spellings
  std::string description;               // one line
  std::string reference;                 // paper/thesis section it implements
  // Kinds of the positional inputs (first = parent for `then`). Empty = not declared: any number
  // of inputs of any kind is accepted. Otherwise the description must give exactly this many.
  std::vector<DataKind> inputs;
  DataKind output = DataKind::Any;
  std::vector<OptionSpec> options;
  // What its output holds that outputs may need (OutputSignature::needs), e.g. "roads": the road
  // network of addRoadsToMesh. Operations taking such a model as positional input keep it.
  std::vector<std::string> provides;
  // What the operation refuses beyond each option's own checks (e.g. rows of an Object table),
  // decidable from the description alone: `check` reports it as `build` would refuse it. Gets the
  // validated arguments (defaults filled) and the pointer of the block's "args"; appends errors
  // to `diags`. May be empty.
  std::function<void(const Args& args, const std::string& pointer, const std::string& id, Diagnostics& diags)> checkArgs;
  // The output is of the kind its positional inputs share (`choose`): check infers it so.
  bool outputKindOfInputs = false;
  // The name of a String argument holding a criterion (scene/expr.hpp) over the quality
  // measures of the positional inputs, which `check` parses and types (`choose`). Empty: none.
  std::string criterionArg = {};
};

struct OutputSignature {
  std::string format;                    // "GLTF"
  std::vector<std::string> aliases;      // "GLB"
  std::string description;
  std::vector<std::string> extensions;   // ".glb", ".gltf"
  std::vector<OptionSpec> constraints;
  // What the format refuses beyond each constraint's own checks (constraints that exclude each
  // other...), decidable from the description alone: `check` reports it as `build` would refuse
  // it. Gets the validated constraints (defaults filled), the pointer of the block's
  // "constraints" and the block's label; appends errors to `diags`. May be empty.
  std::function<void(const Args& constraints, const std::string& pointer, const std::string& id, Diagnostics& diags)> checkConstraints;
  // Whether the output, with these (validated) constraints, places the tiles of its terrain on
  // the globe (3DTILES, GLTF "tiles"), which build refuses for an elevation without CRS: `check`
  // then refuses an elevation acquisition without one in the lineage of its data. May be empty.
  std::function<bool(const Args& constraints)> tilesTerrain;
  // The kinds of data the format can hold (empty: not declared, any). `check` refuses a listed
  // data of a known kind outside them, at its pointer ("/Outputs/i/data/j").
  std::vector<DataKind> holds;
  // A kind the format cannot be written without (Any: none): `check` refuses a "data" list whose
  // kinds are all known and none of them is it, at "/Outputs/i/data" (QUANTIZED_MESH without a
  // terrain model).
  DataKind needs = DataKind::Any;
  // The most data ids "data" may list (0: any): `check` refuses more at "/Outputs/i/data"
  // (GEOTIFF: one raster).
  std::size_t maxData = 0;
  // What one of its listed data must hold (OperationSignature::provides), e.g. "roads" for
  // OPENDRIVE: `check` refuses the output at its "data" when no operation in the lineage of its
  // data (through positional inputs) provides it, and none is an external process (unknown
  // content). Empty = nothing needed. `needsContentHint` is the error's hint.
  std::string needsContent;
  std::string needsContentHint;
};

// Metadata of a source, read without loading its data.
struct SourceInfo {
  DataKind kind = DataKind::Any;
  std::string crs;     // WKT or authority code of the source's effective CRS (io/source_crs.hpp; empty if none)
  Extent extent;       // in that CRS
  std::string driver;  // GDAL driver that opened it
  std::vector<Diagnostic> warnings;  // what check reports about the source (e.g. Crs.Conflict), with pointers
};

struct Catalog {
  std::vector<OperationSignature> operations;
  std::vector<OutputSignature> outputs;
  std::vector<OptionSpec> acquisitionArgs;  // Populate "args"
  // Reads a source's metadata; throws tg::Error when it cannot be opened. May be empty (no probing).
  std::function<SourceInfo(const SourceDecl&)> probe;

  // By name or alias: an exact match first, then a case-insensitive one. nullptr when unknown.
  [[nodiscard]] const OperationSignature* findOperation(const std::string& name) const;
  [[nodiscard]] const OutputSignature* findOutput(const std::string& format) const;
  // Every operation name and alias / output format and alias (for "did you mean").
  [[nodiscard]] std::vector<std::string> operationNames() const;
  [[nodiscard]] std::vector<std::string> outputNames() const;
};

// "elevation", "image", "features", "pointcloud" (or "point cloud", "points"), "model" (or
// "mesh"), "any"; case-insensitive; also accepts toString(DataKind). nullopt when unknown.
std::optional<DataKind> dataKindFromName(const std::string& name);

}  // namespace tg
