// The YAML rig-config loader: the bundled configs load and hold every key; unknown keys, wrong
// types and out-of-range values are one-line errors naming the key.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "services/config/rig_config.hpp"
#include "tests/support/test_paths.hpp"

namespace rigloop::services {
namespace {

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseRigConfig(yaml, "test.yaml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(RigConfig, BundledConfigsLoadWithTheirVariants) {
  const auto closed = LoadRigConfig(testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  const auto open = LoadRigConfig(testing::SourcePath("config/rigs/msp25_bypass_open.yaml"));
  const auto empty = LoadRigConfig(testing::SourcePath("config/rigs/msp25_no_specimen.yaml"));
  EXPECT_FALSE(closed.bypass.open);
  EXPECT_TRUE(closed.damper.present);
  EXPECT_TRUE(open.bypass.open);
  EXPECT_TRUE(open.damper.present);
  EXPECT_FALSE(empty.bypass.open);
  EXPECT_FALSE(empty.damper.present);
  EXPECT_EQ(closed.rig_id, "msp25-sim-bypass-closed");
  EXPECT_EQ(open.rig_id, "msp25-sim-bypass-open");
  EXPECT_EQ(empty.rig_id, "msp25-sim-no-specimen");
  // The bundled values are the rig model's nominal values, i.e. the struct defaults.
  const rig_sim::Msp25Config nominal;
  EXPECT_NEAR(closed.valve.rated_flow_m3_s, nominal.valve.rated_flow_m3_s, 1e-12);
  EXPECT_NEAR(closed.limits.stroke_m, 0.120, 1e-12);
  EXPECT_NEAR(closed.limits.velocity_m_s, 2.0, 1e-12);
  EXPECT_NEAR(closed.rates.controller_hz, 4096.0, 1e-9);
  EXPECT_NEAR(closed.rates.output_hz, 1024.0, 1e-9);
  EXPECT_NEAR(rig_sim::OilColumnFrequencyHz(closed, 0.0), 153.0, 1.5);
}

TEST(RigConfig, EveryKeyIsSpelledOutInEachBundledConfig) {
  for (const char* name : {"msp25_bypass_closed", "msp25_bypass_open", "msp25_no_specimen",
                           "msp25_lab", "msp25_lab_bypass_open"}) {
    const std::string text =
        ReadText(testing::SourcePath(std::string("config/rigs/") + name + ".yaml"));
    for (const std::string& key : RigConfigKeys()) {
      const std::string leaf = key.substr(key.rfind('.') + 1);
      EXPECT_NE(text.find(leaf + ":"), std::string::npos) << name << " lacks " << key;
    }
  }
}

// The plain rigs have every disturbance off; the lab rigs are the plain closed and open rigs with
// all four on and the defaults of the struct (docs/rig_sim.md, "Disturbances").
TEST(RigConfig, LabRigsAreThePlainRigsWithTheDisturbancesOn) {
  const auto closed = LoadRigConfig(testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  const auto open = LoadRigConfig(testing::SourcePath("config/rigs/msp25_bypass_open.yaml"));
  const auto lab = LoadRigConfig(testing::SourcePath("config/rigs/msp25_lab.yaml"));
  const auto lab_open =
      LoadRigConfig(testing::SourcePath("config/rigs/msp25_lab_bypass_open.yaml"));
  for (const auto* plain : {&closed, &open}) {
    EXPECT_FALSE(plain->disturbances.supply_ripple.enabled);
    EXPECT_FALSE(plain->disturbances.supply_drift.enabled);
    EXPECT_FALSE(plain->disturbances.mains_pickup.enabled);
    EXPECT_FALSE(plain->disturbances.frame.enabled);
  }
  const std::string switches =
      "disturbances.supply_ripple.enabled is false in one and true in the other; "
      "disturbances.supply_drift.enabled is false in one and true in the other; "
      "disturbances.mains_pickup.enabled is false in one and true in the other; "
      "disturbances.frame.enabled is false in one and true in the other";
  EXPECT_EQ(RigConfigDifference(closed, lab),
            "rig_id is msp25-sim-bypass-closed in one and msp25-lab-bypass-closed in the other; " +
                switches);
  EXPECT_EQ(
      RigConfigDifference(open, lab_open),
      "rig_id is msp25-sim-bypass-open in one and msp25-lab-bypass-open in the other; " + switches);
  rig_sim::Msp25Config nominal;
  nominal.rig_id = lab.rig_id;
  nominal.disturbances.supply_ripple.enabled = nominal.disturbances.supply_drift.enabled = true;
  nominal.disturbances.mains_pickup.enabled = nominal.disturbances.frame.enabled = true;
  EXPECT_EQ(RigConfigDifference(nominal, lab), "");
  EXPECT_EQ(ErrorOf("disturbances:\n  supply_ripple:\n    pistons: 0\n")
                .find("disturbances.supply_ripple.pistons = 0"),
            std::string("test.yaml: ").size());
  EXPECT_NE(ErrorOf("disturbances:\n  frame:\n    enabled: sometimes\n")
                .find("disturbances.frame.enabled: expected true or false"),
            std::string::npos);
}

TEST(RigConfig, UnknownKeyIsNamed) {
  const std::string e = ErrorOf("model: msp25\nvalve:\n  damping_ratio: 0.7\n  dampnig: 1\n");
  EXPECT_NE(e.find("test.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'valve.dampnig'"), std::string::npos) << e;
  EXPECT_NE(e.find("line 4"), std::string::npos) << e;
  EXPECT_NE(ErrorOf("colour: red\n").find("unknown key 'colour'"), std::string::npos);
}

TEST(RigConfig, OutOfRangeValueIsNamed) {
  const std::string e = ErrorOf("valve:\n  damping_ratio: -0.7\n");
  EXPECT_NE(e.find("valve.damping_ratio = -0.7"), std::string::npos) << e;
  const std::string rates = ErrorOf("rates:\n  controller_hz: 3000\n  output_hz: 1024\n");
  EXPECT_NE(rates.find("rates.controller_hz"), std::string::npos) << rates;
  EXPECT_NE(rates.find("integer multiple"), std::string::npos) << rates;
  const std::string limits = ErrorOf("limits:\n  stroke_m: 0\n");
  EXPECT_NE(limits.find("limits.stroke_m"), std::string::npos) << limits;
}

TEST(RigConfig, WrongTypeAndModelAndSyntaxAreOneLineErrors) {
  const std::string type = ErrorOf("oil:\n  bulk_modulus_pa: stiff\n");
  EXPECT_NE(type.find("oil.bulk_modulus_pa: expected a number, got 'stiff'"), std::string::npos)
      << type;
  EXPECT_NE(ErrorOf("bypass:\n  open: maybe\n").find("bypass.open"), std::string::npos);
  // The road simulators' models are named too (the message said "expected msp25" alone, and
  // `node bridge --rig two_post_halfcar.yaml` "unknown model 'two_post_halfcar'"), with the line
  // as for every other key.
  EXPECT_NE(ErrorOf("rig_id: r\nmodel: shaker\n")
                .find("unknown model 'shaker' (expected msp25; two_post_halfcar or four_poster "
                      "for a road simulator) (line 2)"),
            std::string::npos)
      << ErrorOf("rig_id: r\nmodel: shaker\n");
  EXPECT_NE(ErrorOf("model: four_poster\n")
                .find("model: 'four_poster' is a road simulator; this command takes an MSP25 rig "
                      "(model: msp25) (line 1)"),
            std::string::npos)
      << ErrorOf("model: four_poster\n");
  EXPECT_NE(ErrorOf("solver:\n  formulation: euler\n").find("solver.formulation"),
            std::string::npos);
  const std::string syntax = ErrorOf("valve: [1, 2\n");
  EXPECT_NE(syntax.find("malformed YAML"), std::string::npos) << syntax;
  for (const std::string& message : {type, syntax}) {
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
  EXPECT_THROW(LoadRigConfig("/nonexistent/rig.yaml"), std::invalid_argument);
}

// Issue "Safety first", finding 3: limits.stroke_m: 5.0 on a 250 mm actuator was accepted, and
// a second limits block or a repeated key silently won.
TEST(RigConfig, LimitsBeyondTheActuatorAndDuplicateKeysAreErrorsNamingTheLine) {
  const std::string stroke = ErrorOf("limits:\n  stroke_m: 5.0\n");
  EXPECT_NE(stroke.find("limits.stroke_m = 5: must not exceed half of actuator.stroke_m minus "
                        "end_stops.margin_m = 0.12"),
            std::string::npos)
      << stroke;
  EXPECT_NE(ErrorOf("limits:\n  force_n: 30000\n").find("limits.force_n = 30000"),
            std::string::npos);
  EXPECT_NE(ErrorOf("limits:\n  acceleration_m_s2: 5000\n").find("limits.acceleration_m_s2"),
            std::string::npos);
  const std::string block =
      ErrorOf("limits:\n  stroke_m: 0.1\nrig_id: a\nlimits:\n  stroke_m: 0.2\n");
  EXPECT_NE(block.find("duplicate key 'limits' (line 4; first on line 1)"), std::string::npos)
      << block;
  const std::string key = ErrorOf("limits:\n  stroke_m: 0.1\n  velocity_m_s: 1\n  stroke_m: 0.2\n");
  EXPECT_NE(key.find("duplicate key 'limits.stroke_m' (line 4; first on line 2)"),
            std::string::npos)
      << key;
  EXPECT_EQ(key.find('\n'), std::string::npos) << key;
}

TEST(RigConfig, TheWrittenConfigReadsBackToTheSameRig) {
  const auto closed =
      LoadRigConfig(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  const auto again = ParseRigConfig(RigConfigYaml(closed), "rig.yaml");
  EXPECT_EQ(RigConfigDifference(closed, again), "");
  const auto open =
      LoadRigConfig(rigloop::testing::SourcePath("config/rigs/msp25_bypass_open.yaml"));
  EXPECT_NE(RigConfigDifference(closed, open).find("bypass.open is false in one and true"),
            std::string::npos)
      << RigConfigDifference(closed, open);
}

// solver.max_order and solver.spool_substeps: integers in 1..5 and 1..16, anything else one line
// naming the key.
TEST(RigConfig, TheIntegratorSettingsOutOfRangeAreOneLineNamingTheKey) {
  for (const char* yaml : {"solver:\n  max_order: 6\n", "solver:\n  max_order: 0\n",
                           "solver:\n  max_order: 4.5\n", "solver:\n  spool_substeps: 17\n",
                           "solver:\n  spool_substeps: -1\n", "solver:\n  spool_substeps: two\n"}) {
    const std::string error = ErrorOf(yaml);
    const std::string key = std::string(yaml).find("max_order") != std::string::npos
                                ? "solver.max_order"
                                : "solver.spool_substeps";
    EXPECT_NE(error.find(key), std::string::npos) << yaml << ": " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << error;
  }
  const auto c = ParseRigConfig("solver:\n  max_order: 5\n  spool_substeps: 16\n", "<string>");
  EXPECT_EQ(c.solver.max_order, 5);
  EXPECT_EQ(c.solver.spool_substeps, 16);
}

// A campaign directory's rig.yaml written before the two integrator keys existed ran on order 5
// and two spool substeps (then the code's values): read as that rig, not today's defaults 4 and
// 1, so that its campaign resumes on the rig it ran on; a rig.yaml with the keys is as written.
TEST(RigConfig, ARecordedRigFromBeforeTheIntegratorKeysIsTheRigThatRan) {
  const auto closed =
      LoadRigConfig(rigloop::testing::SourcePath("config/rigs/msp25_bypass_closed.yaml"));
  ASSERT_EQ(closed.solver.max_order, 4);
  ASSERT_EQ(closed.solver.spool_substeps, 1);
  const std::string dir = rigloop::testing::TempDir("recorded_rig");
  const std::string now = RigConfigYaml(closed);
  std::string older;  // the same file without the two keys, as RigConfigYaml wrote it then
  std::istringstream lines(now);
  for (std::string line; std::getline(lines, line);) {
    if (line.find("max_order:") == std::string::npos &&
        line.find("spool_substeps:") == std::string::npos) {
      older += line + "\n";
    }
  }
  ASSERT_NE(older, now);
  bool completed = true;
  const auto recorded = LoadRecordedRigConfig(
      rigloop::testing::WriteText(dir + "/now.yaml", now), &completed);
  EXPECT_FALSE(completed);
  EXPECT_EQ(RigConfigDifference(closed, recorded), "");
  const auto ran = LoadRecordedRigConfig(
      rigloop::testing::WriteText(dir + "/older.yaml", older), &completed);
  EXPECT_TRUE(completed);
  EXPECT_EQ(ran.solver.max_order, 5);
  EXPECT_EQ(ran.solver.spool_substeps, 2);
  EXPECT_EQ(RigConfigDifference(closed, ran),
            "solver.max_order is 4 in one and 5 in the other; solver.spool_substeps is 1 in one "
            "and 2 in the other");
  // Written again, it reads back as the rig that ran (a resume completes DIR/rig.yaml so).
  const auto again = LoadRecordedRigConfig(
      rigloop::testing::WriteText(dir + "/again.yaml", RigConfigYaml(ran)), &completed);
  EXPECT_FALSE(completed);
  EXPECT_EQ(RigConfigDifference(ran, again), "");
  // One written before solver.libm_functions (issue 17, eighth pass) ran on libm's tanh and pow,
  // whatever the default (false since the tenth pass: the rig as written now has it false).
  auto own = closed;
  ASSERT_FALSE(own.solver.libm_functions);
  const std::string own_now = RigConfigYaml(own);
  std::string before_libm_key;
  std::istringstream lines_now(own_now);
  for (std::string line; std::getline(lines_now, line);) {
    if (line.find("libm_functions:") == std::string::npos) before_libm_key += line + "\n";
  }
  ASSERT_NE(before_libm_key, own_now);
  const auto ran_on_libm = LoadRecordedRigConfig(
      rigloop::testing::WriteText(dir + "/before_libm_key.yaml", before_libm_key), &completed);
  EXPECT_TRUE(completed);
  EXPECT_TRUE(ran_on_libm.solver.libm_functions);
  EXPECT_EQ(RigConfigDifference(own, ran_on_libm),
            "solver.libm_functions is false in one and true in the other");
}

TEST(RigConfig, LibmFunctionsIsABooleanDefaultFalse) {
  EXPECT_FALSE(ParseRigConfig("rig_id: bench-2\n", "<string>").solver.libm_functions);
  EXPECT_TRUE(
      ParseRigConfig("solver:\n  libm_functions: true\n", "<string>").solver.libm_functions);
  const std::string error = ErrorOf("solver:\n  libm_functions: sometimes\n");
  EXPECT_NE(error.find("solver.libm_functions"), std::string::npos) << error;
  EXPECT_EQ(error.find('\n'), std::string::npos) << error;
}

TEST(RigConfig, OmittedKeysKeepTheNominalDefaults) {
  const auto c = ParseRigConfig("rig_id: bench-2\nbypass:\n  open: true\n", "<string>");
  EXPECT_EQ(c.rig_id, "bench-2");
  EXPECT_TRUE(c.bypass.open);
  EXPECT_NEAR(c.actuator.moving_mass_kg, 12.0, 1e-12);
}

}  // namespace
}  // namespace rigloop::services
