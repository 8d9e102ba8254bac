// Particle sets (include/ddem/specimen/sets.hpp): layer max/min with explicit and default
// tolerance, plane, box, ids, all, against brute-force selections written out by hand; empty
// selections and bad ids are InputErrors naming the set.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ddem/specimen/sets.hpp"

namespace ddem {
namespace {

using Ids = std::vector<std::int64_t>;
const std::string kFile = "scenario.yaml";

// Seven particles with hand-picked coordinates; min radius 0.4 (default tolerance 0.2).
SpecimenParticles sample() {
  SpecimenParticles s;
  s.x = {{0, 0, 0},   {1, 0, 0.15},  {0, 1, -0.25}, {2, 2, 5},
         {1, 1, 4.9}, {0.5, 3, 4.7}, {-1, -1, 2.5}};
  s.radius = {0.5, 0.5, 0.4, 0.5, 0.6, 0.5, 0.5};
  return s;
}

SetSpec set_of(SetSpec::Kind kind, const std::string& name = "s") {
  SetSpec s;
  s.name = name;
  s.kind = kind;
  return s;
}

// Top layer along z: max z = 5; explicit tolerance 0.15 gives {3, 4}; 0.35 adds 5 (4.7).
TEST(SelectParticles, LayerMaxExplicitTolerance) {
  SetSpec s = set_of(SetSpec::Kind::layer);
  s.axis = 2;
  s.layer_max = true;
  s.tolerance = 0.15;
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{3, 4}));
  s.tolerance = 0.35;
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{3, 4, 5}));
  s.tolerance = 0.0;
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{3}));
}

// Bottom layer along z, default tolerance 0.5 * min radius = 0.2: min z = -0.25 selects 2, 0
// (|0 + 0.25| = 0.25 > 0.2 excluded); along x the min is -1 -> {6}.
TEST(SelectParticles, LayerMinDefaultTolerance) {
  SetSpec s = set_of(SetSpec::Kind::layer);
  s.axis = 2;
  s.layer_max = false;
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{2}));
  s.tolerance = 0.25;
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{0, 2}));
  s.tolerance = -1;
  s.axis = 0;
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{6}));
  s.axis = 1;
  s.layer_max = true;  // max y = 3 -> {5}
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{5}));
}

// Plane x = 1 with default tolerance 0.2: {1, 4}; with tolerance 0.5 also x = 0.5 (5) and 1.5 none.
TEST(SelectParticles, Plane) {
  SetSpec s = set_of(SetSpec::Kind::plane);
  s.axis = 0;
  s.value = 1.0;
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{1, 4}));
  s.tolerance = 0.5;
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{1, 4, 5}));
  s.axis = 1;
  s.value = 0.0;
  s.tolerance = 1e-12;
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{0, 1}));
}

// Box [0,1] x [0,1] x [-1,1] (closed): {0, 1, 2}; a point on the face is inside.
TEST(SelectParticles, Box) {
  SetSpec s = set_of(SetSpec::Kind::box);
  s.box_min = {0, 0, -1};
  s.box_max = {1, 1, 1};
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{0, 1, 2}));
  s.box_min = {-5, -5, 2.5};
  s.box_max = {5, 5, 4.9};
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{4, 5, 6}));
}

// Ids: sorted ascending, duplicates removed; out of range (-1 or N) -> InputError naming the set.
TEST(SelectParticles, IdsAndOutOfRange) {
  SetSpec s = set_of(SetSpec::Kind::ids, "probe");
  s.ids = {5, 0, 3, 5};
  EXPECT_EQ(select_particles(s, sample(), kFile), (Ids{0, 3, 5}));
  for (std::int64_t bad : {std::int64_t{-1}, std::int64_t{7}}) {
    s.ids = {1, bad};
    try {
      select_particles(s, sample(), kFile);
      ADD_FAILURE() << "no InputError for id " << bad;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("sets.probe"), std::string::npos) << msg;
      EXPECT_NE(msg.find(kFile), std::string::npos) << msg;
    }
  }
}

// All: every particle 0..N-1.
TEST(SelectParticles, All) {
  EXPECT_EQ(select_particles(set_of(SetSpec::Kind::all), sample(), kFile),
            (Ids{0, 1, 2, 3, 4, 5, 6}));
}

// Empty selection of any kind -> InputError naming the set and the scenario file.
TEST(SelectParticles, EmptySelectionThrowsNamingSet) {
  std::vector<SetSpec> empties;
  {
    SetSpec s = set_of(SetSpec::Kind::plane, "nothing_here");
    s.axis = 2;
    s.value = 100.0;
    empties.push_back(s);
  }
  {
    SetSpec s = set_of(SetSpec::Kind::box, "empty_box");
    s.box_min = {10, 10, 10};
    s.box_max = {11, 11, 11};
    empties.push_back(s);
  }
  {
    SetSpec s = set_of(SetSpec::Kind::ids, "no_ids");
    empties.push_back(s);
  }
  for (const auto& s : empties) {
    try {
      select_particles(s, sample(), kFile);
      ADD_FAILURE() << "no InputError for " << s.name;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("sets." + s.name), std::string::npos) << msg;
      EXPECT_NE(msg.find(kFile), std::string::npos) << msg;
    }
  }
  // An empty specimen: even "all" selects nothing.
  EXPECT_THROW(select_particles(set_of(SetSpec::Kind::all), SpecimenParticles{}, kFile),
               InputError);
}

// find_set returns the named set; an undefined name is an InputError naming it.
TEST(FindSet, ByName) {
  const std::vector<SetSpec> sets = {set_of(SetSpec::Kind::all, "a"),
                                     set_of(SetSpec::Kind::layer, "top")};
  EXPECT_EQ(&find_set(sets, "top", kFile), &sets[1]);
  try {
    find_set(sets, "bottom", kFile);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bottom"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ddem
