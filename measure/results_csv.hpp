// Results as a table: one row per result, one column per leaf of the result JSON, for
// pandas and spreadsheets (DIR/results.csv, `bvhlab summary --csv`). The flattening
// rule lives here alone, so the CSV and any other reader built on flatten_results (the
// Python module's load_results) give the same columns; docs/experiments.md, "The CSV",
// states it for readers that are not built on it.
//
// The rule, as pandas.json_normalize(results, sep=".") would give it:
//  - an object's members become columns named by their keys joined with '.', depth
//    first, in the order the JSON holds them (build.time_ms.median); an empty object
//    gives no column;
//  - every other value is one cell: a string its text, a number as the JSON writes it
//    (the shortest text that reads back to the same double), true/false as `true`/
//    `false`, null an empty cell, an array its compact JSON text (`[0.5,1,2]`);
//  - the columns are the union over all results, in order of first appearance; a
//    result without one has an empty cell there.
#pragma once

#include <string>
#include <vector>

#include "measure/report.hpp"

namespace bvhlab {

struct FlatTable {
  std::vector<std::string> columns;
  // rows[i][j]: result i's value of column j; a scalar (string, number, boolean), an
  // array's JSON text as a string, or null where the result has no such value.
  std::vector<std::vector<Json>> rows;
};

// One result's (column, value) pairs in order. Throws InputError when two keys flatten
// to one name ({"a.b": 1, "a": {"b": 2}}); `what` names the result in that message.
std::vector<std::pair<std::string, Json>> flatten_result(const Json& result, const std::string& what = "result");

// `results`: an array of bvhlab.result/1 objects.
FlatTable flatten_results(const Json& results);

// RFC 4180: comma-separated, a header row, '\n' line ends; a cell is quoted (with its
// quotes doubled) when it holds a comma, a quote, a CR or an LF.
std::string to_csv(const FlatTable& table);
inline std::string results_csv(const Json& results) { return to_csv(flatten_results(results)); }

}  // namespace bvhlab
