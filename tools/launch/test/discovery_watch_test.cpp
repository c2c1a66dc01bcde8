#include "discovery_watch.hpp"

#include <gtest/gtest.h>

namespace harrier::launch {
namespace {

using Endpoint = DiscoveryWatch::Endpoint;

TEST(DiscoveryWatchTest, AParticipantThatJoinsAgainKeepsItsEndpointsWhenTheOldOneGoes) {
  DiscoveryWatch w;
  const std::vector<Endpoint> expected = {{"planner_a", "harrier/trajectory", true},
                                          {"planner_a", "harrier/state", false}};
  // Given planner_a's first participant, discovered with its endpoints
  w.OnParticipant("old", "planner_a", true);
  w.OnEndpoint("old", "harrier/trajectory", true, true);
  w.OnEndpoint("old", "harrier/state", false, true);
  EXPECT_TRUE(w.Missing(expected).empty());
  // When it joins the domain again as a new participant, and the old one's lease expires
  // after that (it left silently)
  w.OnParticipant("new", "planner_a", true);
  w.OnEndpoint("new", "harrier/trajectory", true, true);
  w.OnEndpoint("new", "harrier/state", false, true);
  w.OnParticipant("old", "planner_a", false);
  // Then nothing is missing, and planner_a is alive
  EXPECT_TRUE(w.Missing(expected).empty());
  EXPECT_EQ(w.Participants().count("planner_a"), 1u);
  // and once the new one goes too, its endpoints are missing
  w.OnParticipant("new", "planner_a", false);
  EXPECT_EQ(w.Missing(expected).size(), 2u);
  EXPECT_EQ(w.Participants().count("planner_a"), 0u);
}

TEST(DiscoveryWatchTest, EndpointsBeforeTheirParticipantCountOnceItArrives) {
  DiscoveryWatch w;
  w.OnEndpoint("p", "harrier/command", true, true);
  EXPECT_EQ(w.Missing({{"tracker", "harrier/command", true}}).size(), 1u);
  w.OnParticipant("p", "tracker", true);
  EXPECT_TRUE(w.Missing({{"tracker", "harrier/command", true}}).empty());
  w.OnEndpoint("p", "harrier/command", true, false);
  EXPECT_EQ(w.Missing({{"tracker", "harrier/command", true}}).size(), 1u);
}

}  // namespace
}  // namespace harrier::launch
