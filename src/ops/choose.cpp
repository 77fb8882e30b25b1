// choose: the best of several candidate data under a criterion over their quality measures.
// Paper section 5 (perspectives): "choosing automatically the best of two sources under an
// objective criterion, such as approximation error on the CRS or comparison with another data
// marked as trustworthy". The decision itself is the evaluator's (graph/decisions.cpp), so that
// the node cache keys the chosen candidate, not the criterion (docs/incremental.md).
#include "ops/registry.hpp"

namespace tg {

OperationDef chooseOperation() {
  OperationDef def;
  auto& s = def.signature;
  s.name = "choose";
  s.aliases = {"selectBest", "chooseSource"};
  s.description =
      "The candidate (positional inputs: two or more data ids of one kind) whose criterion, an expression over its quality "
      "measures (docs/language.md \"Quality measures\"), is the least (goal minimise) or the greatest (maximise), under a new "
      "id; skipped candidates are left out; the build report lists every candidate's value.";
  s.reference = "paper 5 (perspectives: source selection by an objective criterion)";
  s.output = DataKind::Any;
  s.outputKindOfInputs = true;
  s.criterionArg = "criterion";
  s.options = {
      option("criterion", OptionType::String,
             "expression over the candidate's measures, e.g. nodata_share, rmse_vs:Trusted, resolution, "
             "crs_accuracy, or nodata_share * 10 + rmse_vs:Trusted (a measure that is unknown never wins)")
          .req(),
      enumOption("goal", {"minimise", "maximise", "minimize", "maximize"}, "whether the least or the greatest value wins (ties: the first candidate)")
          .def("minimise"),
  };
  def.run = [](OpContext& ctx) -> DataValue {
    const auto* d = ctx.eval.decision(ctx.node.id);
    if (!d || d->chosen.empty()) ctx.fail("no candidate to choose from", "give two or more data ids in \"input\"");
    return ctx.get(d->chosen);
  };
  return def;
}

}  // namespace tg
