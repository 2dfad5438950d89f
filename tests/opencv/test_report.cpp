// gestalt eval --report renders in a real browser: headless Chromium (Debian's `chromium`) loads
// the page without console messages, every embedded image decodes, and its screenshot shows the
// summary table and the per-object scatter. OpenCV decodes the screenshot.
#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "test_util.hpp"

using gestalt::test::run_cli;
using gestalt::test::slurp;
namespace fs = std::filesystem;

namespace {
struct Box {
  int x = 0, y = 0, w = 0, h = 0;
};

// The page's data-layout attribute: "id:x,y,w,h;id:...".
std::map<std::string, Box> parse_layout(const std::string& dom) {
  std::map<std::string, Box> out;
  const auto at = dom.find("data-layout=\"");
  if (at == std::string::npos) return out;
  std::stringstream ss(dom.substr(at + 13, dom.find('"', at + 13) - at - 13));
  std::string item;
  while (std::getline(ss, item, ';')) {
    Box b;
    char name[64] = {};
    if (std::sscanf(item.c_str(), "%63[^:]:%d,%d,%d,%d", name, &b.x, &b.y, &b.w, &b.h) == 5) out[name] = b;
  }
  return out;
}

// Pixels inside the box that are dark (text, lines) and that are strongly coloured (plot points).
std::pair<int, int> ink_in(const cv::Mat& shot, const Box& b) {
  int dark = 0, colored = 0;
  for (int y = std::max(0, b.y); y < std::min(shot.rows, b.y + b.h); ++y)
    for (int x = std::max(0, b.x); x < std::min(shot.cols, b.x + b.w); ++x) {
      const cv::Vec3b p = shot.at<cv::Vec3b>(y, x);
      const int lo = std::min({p[0], p[1], p[2]}), hi = std::max({p[0], p[1], p[2]});
      dark += hi < 110;
      colored += hi - lo > 60;
    }
  return {dark, colored};
}
// Loads the page in headless Chromium: no console output, every image decoded (the page's own
// check, tools/cli/report_html.hpp), `images` images, and the boxes of `ids` inside a 1400 × 1600
// screenshot with text or lines in each and colour in `colored_id`. Returns false when there is
// no browser.
bool check_in_browser(const fs::path& page, const fs::path& work, std::size_t images, const std::vector<std::string>& ids,
                      const std::string& colored_id) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) {
    WARN("skipped the browser part: chromium is not installed (apt-get install chromium)");
    return false;
  }
  const std::string browser = "chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --user-data-dir=\"" + (work / "profile").string() +
                              "\" --enable-logging=stderr --v=0 --window-size=1400,1600 ";
  const std::string url = "file://" + fs::absolute(page).string();
  REQUIRE(std::system(
              (browser + "--dump-dom \"" + url + "\" >\"" + (work / "dom.html").string() + "\" 2>\"" + (work / "log.txt").string() + "\"").c_str()) ==
          0);
  const std::string dom = slurp(work / "dom.html"), log = slurp(work / "log.txt");
  // Console output of the page (script errors, failed loads, console.*) is logged as CONSOLE lines.
  std::string console;
  std::istringstream lines(log);
  for (std::string l; std::getline(lines, l);)
    if (l.find("CONSOLE") != std::string::npos) console += l + "\n";
  INFO(console);
  CHECK(console.empty());
  CHECK(dom.find("data-ready=\"1\"") != std::string::npos);
  CHECK(dom.find("data-errors=\"0\"") != std::string::npos);
  CHECK(dom.find("data-images=\"" + std::to_string(images) + "\"") != std::string::npos);
  const auto layout = parse_layout(dom);
  const fs::path shot = work / "shot.png";
  REQUIRE(std::system((browser + "--screenshot=\"" + shot.string() + "\" \"" + url + "\" >/dev/null 2>&1").c_str()) == 0);
  const cv::Mat img = cv::imread(shot.string(), cv::IMREAD_COLOR);
  REQUIRE(!img.empty());
  CHECK(img.cols == 1400);
  CHECK(img.rows == 1600);
  // Each box lies inside the screenshot, and the screenshot shows it: text, axes, lines.
  for (const auto& id : ids) {
    REQUIRE(layout.count(id));
    const Box b = layout.at(id);
    INFO(id << " at " << b.x << "," << b.y << " size " << b.w << "x" << b.h);
    CHECK(b.w > 100);
    CHECK(b.h > 40);
    CHECK(b.x + b.w <= img.cols);
    CHECK(b.y + b.h <= img.rows);
    CHECK(ink_in(img, b).first > 500);
  }
  CHECK(ink_in(img, layout.at(colored_id)).second > 50);  // the plot's coloured points or lines
  // The whole screenshot is not blank: images are colourful, the page is mostly not white.
  const auto [all_dark, all_colored] = ink_in(img, Box{0, 0, img.cols, img.rows});
  CHECK(all_colored > 10000);
  CHECK(all_dark > 5000);
  return true;
}

// Four learn scenes (one per category) linked into dir/scenes, or two synthetic ones without the data.
std::size_t make_scenes(const fs::path& dir) {
  const fs::path scenes = dir / "scenes";
  fs::create_directories(scenes);
  std::size_t frames = 0;
  if (const auto learn = gestalt::test::data_file("mOSD/learn/learn1.pcd")) {
    for (const char* name : {"learn1.pcd", "learn20.pcd", "learn28.pcd", "learn36.pcd"}) {
      fs::create_symlink(fs::path(*learn).parent_path() / name, scenes / name);
      ++frames;
    }
  } else {
    for (const char* seed : {"3", "4"}) {
      REQUIRE(run_cli(std::string("synth --seed ") + seed + " --out \"" + scenes.string() + "\"", dir).rc == 0);
      ++frames;
    }
  }
  return frames;
}
}  // namespace

TEST_CASE("report: eval --report opens in headless Chromium with the table and the scatter", "[cli][report][opencv]") {
  const fs::path dir = fs::temp_directory_path() / ("gestalt_report_" + std::to_string(::getpid()));
  const std::size_t frames = make_scenes(dir);
  const fs::path rep = dir / "report";
  const auto run = run_cli(
      "eval --data \"" + (dir / "scenes").string() + "\" --model \"" GESTALT_SOURCE_DIR "/models/structural\" --report \"" + rep.string() + "\"",
      dir);
  INFO(run.err);
  REQUIRE(run.rc == 0);
  const fs::path page = rep / "index.html";
  REQUIRE(fs::exists(page));
  CHECK(fs::file_size(page) < 5u * 1000 * 1000);
  const std::string html = slurp(page);
  for (const char* part : {"id=\"summary\"", "id=\"per-category\"", "id=\"scatter\"", "id=\"timings\"", "Table 4.7"})
    CHECK(html.find(part) != std::string::npos);
  check_in_browser(page, dir, 2 * frames, {"summary", "scatter"}, "scatter");
  fs::remove_all(dir);
}

TEST_CASE("report: eval --stage shapes --report opens in headless Chromium with the budget curve", "[cli][report][opencv]") {
  const fs::path dir = fs::temp_directory_path() / ("gestalt_shapes_report_" + std::to_string(::getpid()));
  const std::size_t frames = make_scenes(dir);
  const fs::path rep = dir / "report";
  const auto run =
      run_cli("eval --stage shapes --budget-ms 30,60 --data \"" + (dir / "scenes").string() + "\" --report \"" + rep.string() + "\"", dir);
  INFO(run.err);
  REQUIRE(run.rc == 0);
  const fs::path page = rep / "index.html";
  REQUIRE(fs::exists(page));
  check_in_browser(page, dir, frames, {"budgets", "budget-curve", "per-category"}, "budget-curve");
  // Bad uses are refused by name.
  const auto both = run_cli("eval --stage shapes --roi-from-gt --data \"" + (dir / "scenes").string() + "\" --report \"" + rep.string() + "\"", dir);
  CHECK(both.rc != 0);
  CHECK(both.err.find("--roi-from-gt") != std::string::npos);
  const auto negative = run_cli("eval --data \"" + (dir / "scenes").string() + "\" --report \"" + rep.string() + "\" --report-frames -1", dir);
  CHECK(negative.rc != 0);
  CHECK(negative.err.find("--report-frames") != std::string::npos);
  fs::remove_all(dir);
}
