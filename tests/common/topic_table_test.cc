// idl/README.md's topic table against the code (issue 30 item 6): the same topics as
// common/topics.h, each with its type, and the QoS its row names first (the writer's) is the writer
// profile's of deploy/dds/ (qos.xml with single_host.xml, as run_system.sh loads them).
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "common/dds.h"
#include "common/raw_dds.h"
#include "common/topic_catalogue.h"
#include "tests/support/test_support.h"

namespace asparagus {
namespace {

struct Row {
  std::string type;  // "asparagus_msgs/GroundTile"
  std::string qos;   // the QoS column's text
};

std::vector<std::string> Cells(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  std::getline(in, cell, '|');  // before the first '|'
  while (std::getline(in, cell, '|')) cells.push_back(cell);
  return cells;
}

// The rows of the table whose first cell is a topic (`rt/...`), by topic.
std::map<std::string, Row> TopicTable() {
  std::ifstream in(ASPARAGUS_SOURCE_DIR "/idl/README.md");
  EXPECT_TRUE(in.good()) << "cannot read idl/README.md";
  std::map<std::string, Row> rows;
  const std::regex topic(R"(^\s*`(rt/[a-z_/]+)`\s*$)"), type(R"(^\s*`([a-z_]+/[A-Za-z]+)`)");
  std::string line;
  std::smatch m;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = Cells(line);
    if (cells.size() < 3 || !std::regex_match(cells[0], m, topic)) continue;
    const std::string name = m[1];
    EXPECT_TRUE(std::regex_search(cells[1], m, type)) << name << ": no `package/Type` first in " << cells[1];
    rows[name] = {m[1], cells[2]};
  }
  return rows;
}

// The first of `words` in `text` (the one a reader meets first), or "".
std::string First(const std::string& text, const std::vector<std::string>& words) {
  size_t best = std::string::npos;
  std::string found;
  for (const std::string& w : words) {
    const size_t at = text.find(w);
    if (at < best) best = at, found = w;
  }
  return found;
}

TEST(TopicTableTest, ListsEveryTopicWithItsTypeAndItsWritersQos) {
  testing::LoadSourceProfiles();
  dds::Participant participant(testing::TestDomainId(), "topic_table_test");
  const std::map<std::string, Row> table = TopicTable();
  EXPECT_EQ(table.size(), dds::TopicCatalogue().size());
  for (const dds::CatalogueTopic& t : dds::TopicCatalogue()) {
    SCOPED_TRACE(t.name);
    auto it = table.find(t.name);
    ASSERT_NE(it, table.end()) << "no row in idl/README.md";
    const Row& row = it->second;
    // "asparagus_msgs::msg::GroundTile" is written "asparagus_msgs/GroundTile".
    EXPECT_EQ(std::regex_replace(t.idl_type, std::regex("::msg::"), "/"), row.type);
    const EndpointQos writer = dds::WriterProfileQos(participant, t.qos_profile);
    EXPECT_EQ(First(row.qos, {"reliable", "best effort"}),
              writer.reliability == EndpointQos::Reliability::kReliable ? "reliable" : "best effort")
        << row.qos;
    EXPECT_EQ(First(row.qos, {"transient local", "volatile"}),
              writer.durability == EndpointQos::Durability::kTransientLocal ? "transient local" : "volatile")
        << row.qos;
    std::smatch depth;
    ASSERT_TRUE(std::regex_search(row.qos, depth, std::regex(R"(keep last (\d+))"))) << row.qos;
    EXPECT_EQ(std::stoi(depth[1]), writer.depth) << row.qos;
  }
}

}  // namespace
}  // namespace asparagus
