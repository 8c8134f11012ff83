// Truth tables (CSV, JSON) and the generic CSV reader.
#include <cmath>
#include <nlohmann/json.hpp>

#include "io_test_util.h"
#include "starsim/io/csv.h"
#include "starsim/io/frame.h"
#include "starsim/io/truth.h"

using namespace starsim;
using namespace starsim::io;
namespace fs = std::filesystem;
using iotest::input_error;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

namespace {

std::vector<TruthRow> sample_rows() {
  return {
      {0, 1, 1023.5, 1024.0 / 3.0, 1234.5678901234567, 6.0, 0.0, -1e-17},
      {0, 2, 0.0, 2047.25, 1e-300, std::nan(""), 8.0, 8.000000000000002},
      {7, 123456789012, -0.5, 1e15 + 0.125, 5e9, -1.46, -9.0, 0.1},
  };
}

void check_same(const std::vector<TruthRow>& a, const std::vector<TruthRow>& b) {
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    TruthRow x = a[i], y = b[i];
    CHECK(std::isnan(x.magnitude) == std::isnan(y.magnitude));
    if (std::isnan(x.magnitude)) x.magnitude = y.magnitude = 0;
    CHECK(x == y);  // exact: shortest round-trip decimal
  }
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), {}};
}

}  // namespace

TEST_CASE("truth CSV is a plain table (one header row, no comment lines) that parses back to the rows written") {
  const auto dir = iotest::fresh_dir("truth_csv");
  auto rows = sample_rows();
  rows[0].in_frame = false;
  rows[0].flux_in_frame_e = 0.25;
  write_truth_csv(dir / "truth.csv", rows);
  const std::string text = slurp(dir / "truth.csv");
  CHECK_THAT(text, StartsWith("frame,star_id,x_px,y_px,flux_e,magnitude,field_x_deg,field_y_deg,in_frame,flux_in_frame_e\n"));
  CHECK(text.find('#') == std::string::npos);
  CHECK_THAT(text, Contains(",2047.25,1e-300,,8,"));  // NaN magnitude is an empty field
  check_same(read_truth_csv(dir / "truth.csv"), rows);
}

TEST_CASE("truth JSON parses back to exactly the rows written and has the convention field") {
  const auto dir = iotest::fresh_dir("truth_json");
  const auto rows = sample_rows();
  write_truth_json(dir / "truth.json", rows);
  const auto j = nlohmann::json::parse(slurp(dir / "truth.json"));
  CHECK(j.at("convention") == "0-based, pixel centre at integer, x=column, y=row; FITS pixel = x+1");
  CHECK(j.at("units").at("flux_e") == "electron");
  CHECK(j.at("rows").size() == 3);
  CHECK(j.at("rows")[1].at("magnitude").is_null());
  CHECK(j.at("rows")[2].at("star_id") == 123456789012LL);
  check_same(read_truth_json(dir / "truth.json"), rows);
}

TEST_CASE("truth CSV reader finds columns by name in any order and treats a missing magnitude as NaN") {
  const auto dir = iotest::fresh_dir("truth_reorder");
  std::ofstream(dir / "t.csv") << "star_id,frame,y_px,x_px,field_y_deg,field_x_deg,flux_e\n5,2,10.5,20.25,1,2,300\n";
  const auto rows = read_truth_csv(dir / "t.csv");
  REQUIRE(rows.size() == 1);
  CHECK(rows[0].star_id == 5);
  CHECK(rows[0].frame == 2);
  CHECK(rows[0].x_px == 20.25);
  CHECK(rows[0].y_px == 10.5);
  CHECK(rows[0].field_x_deg == 2.0);
  CHECK(std::isnan(rows[0].magnitude));
}

TEST_CASE("truth readers: missing file, missing column, bad number and bad JSON name the file") {
  const auto dir = iotest::fresh_dir("truth_errors");
  CHECK_THAT(input_error([&] { read_truth_csv(dir / "absent.csv"); }), Contains("absent.csv") && Contains("does not exist"));
  CHECK_THAT(input_error([&] { read_truth_json(dir / "absent.json"); }), Contains("absent.json"));
  std::ofstream(dir / "nocol.csv") << "frame,star_id,x_px\n1,2,3\n";
  CHECK_THAT(input_error([&] { read_truth_csv(dir / "nocol.csv"); }), Contains("nocol.csv") && Contains("'y_px'"));
  std::ofstream(dir / "badnum.csv")
      << "# c\nframe,star_id,x_px,y_px,flux_e,magnitude,field_x_deg,field_y_deg\n0,1,2,3,4,5,6,7\n0,1,abc,3,4,5,6,7\n";
  CHECK_THAT(input_error([&] { read_truth_csv(dir / "badnum.csv"); }),
             Contains("badnum.csv:4") && Contains("x_px") && Contains("'abc'"));
  std::ofstream(dir / "bad.json") << "{\"rows\": [ {\"frame\": 1,";
  const std::string msg = input_error([&] { read_truth_json(dir / "bad.json"); });
  CHECK_THAT(msg, Contains("bad.json") && Contains("JSON"));
  CHECK(msg.find('\n') == std::string::npos);
  std::ofstream(dir / "nofield.json") << R"({"rows": [{"frame": 1, "star_id": 2}]})";
  CHECK_THAT(input_error([&] { read_truth_json(dir / "nofield.json"); }), Contains("rows[0].x_px"));
}

TEST_CASE("CSV reader: comments, blank lines, quotes, CRLF and blanks around fields") {
  const std::string text =
      "# commanded turntable angles\r\n"
      "\r\n"
      "position, angle_arcsec ,label\r\n"
      "0, 0.0, \"start, centre\"\r\n"
      "# mid-table comment\n"
      "1,1.5,\"say \"\"hi\"\"\"\n"
      "2,-3e-1,\n"
      "3,nan,\"multi\nline\"";
  const CsvTable t = CsvTable::parse(text, "angles.csv");
  CHECK(t.columns() == std::vector<std::string>{"position", "angle_arcsec", "label"});
  CHECK(t.comments() == std::vector<std::string>{"commanded turntable angles", "mid-table comment"});
  REQUIRE(t.rows() == 4);
  CHECK(t.text(0, 2) == "start, centre");
  CHECK(t.text(1, 2) == "say \"hi\"");
  CHECK(t.empty(2, 2));
  CHECK(t.text(3, 2) == "multi\nline");
  const auto a = t.numbers("angle_arcsec");
  CHECK(a[0] == 0.0);
  CHECK(a[1] == 1.5);
  CHECK(a[2] == -0.3);
  CHECK(std::isnan(a[3]));
  CHECK(t.integer(3, t.column("position")) == 3);
  CHECK(t.line(1) == 6);
}

TEST_CASE("CSV reader errors name the source and line: wrong field count, unterminated quote, no header") {
  CHECK_THAT(input_error([] { CsvTable::parse("a,b\n1,2\n3\n", "t.csv"); }),
             Contains("t.csv:3") && Contains("1 fields, but the header has 2"));
  CHECK_THAT(input_error([] { CsvTable::parse("a,b\n1,\"2\n", "q.csv"); }), Contains("q.csv:2") && Contains("unterminated"));
  CHECK_THAT(input_error([] { CsvTable::parse("# only a comment\n\n", "e.csv"); }), Contains("e.csv") && Contains("no header"));
  CHECK_THAT(input_error([] { CsvTable::parse("a,a\n", "d.csv"); }), Contains("repeats column 'a'"));
  const CsvTable t = CsvTable::parse("x,name\n1.5,abc\n", "n.csv");
  CHECK_THAT(input_error([&] { t.number(0, 1); }), Contains("n.csv:2") && Contains("'name'") && Contains("'abc'"));
  CHECK_THAT(input_error([&] { t.integer(0, 0); }), Contains("'1.5' is not an integer"));
  CHECK_THAT(input_error([&] { t.column("y"); }), Contains("no column 'y'") && Contains("x, name"));
}

TEST_CASE("csv_field output reads back as the same cells, empty values and a leading BOM included") {
  const std::vector<std::string> values = {"plain", "a,b",          "say \"x\"", " padded ", "#not a comment",
                                           "two\nlines", "", "\xEF\xBB\xBFbom", ""};
  // One column: an empty value must not become a blank (skipped) line. The
  // header is a BOM-led name too: the reader strips only the file's own BOM.
  std::string text = csv_field("\xEF\xBB\xBFv") + "\n";
  for (const auto& v : values) text += csv_field(v) + "\n";
  const CsvTable t = CsvTable::parse(text, "f.csv");
  CHECK(t.columns() == std::vector<std::string>{"\xEF\xBB\xBFv"});
  REQUIRE(t.rows() == values.size());
  for (std::size_t i = 0; i < values.size(); ++i) CHECK(t.text(i, 0) == values[i]);
}

// (Its time is checked by the fuzz regression replay, scripts/fuzz.sh, not here.)
TEST_CASE("A CSV header of 20000 columns parses and a repeated name among them is found") {
  std::string header, row;
  for (int i = 0; i < 20000; ++i) {
    header += (i ? "," : "") + std::string("c") + std::to_string(i);
    row += i ? ",1" : "1";
  }
  const CsvTable t = CsvTable::parse(header + "\n" + row + "\n", "wide.csv");
  CHECK(t.columns().size() == 20000);
  CHECK_THAT(input_error([&] { CsvTable::parse(header + ",c17\n", "wide.csv"); }), Contains("repeats column 'c17'"));
}

TEST_CASE("A number with two signs is not a number") {
  const CsvTable t = CsvTable::parse("x\n+-1.5\n+1.5\n-1.5\n", "s.csv");
  CHECK_THAT(input_error([&] { t.number(0, 0); }), Contains("s.csv:2") && Contains("not a number"));
  CHECK(t.number(1, 0) == 1.5);
  CHECK(t.number(2, 0) == -1.5);
}

TEST_CASE("read_csv of a missing file is an InputError naming it") {
  CHECK_THAT(input_error([] { read_csv("no/such/angles.csv"); }), Contains("no/such/angles.csv") && Contains("does not exist"));
}
