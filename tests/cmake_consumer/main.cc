// Links an installed mtpbench: steps a task without a renderer (mtp_tasks) and lists the
// registered policies (mtp_policy, libtorch). Prints, per line: the version, the reward after
// each of 5 steps holding still (gripper open) of PushCube from seed 3 (%.17g, compared with
// `mtpbench env`), and the policy names.
#include <cstdio>

#include "common/build_info.h"
#include "policy/registry.h"
#include "tasks/env.h"

int main() {
  std::printf("mtpbench %s\n", mtp::BuildVersion());
  mtp::tasks::EnvConfig config;
  config.task = "PushCube";
  config.Validate();
  mtp::tasks::Env env(config);
  env.Reset(3);
  Eigen::VectorXd hold = Eigen::VectorXd::Zero(env.action_dim());
  hold[env.action_dim() - 1] = 1;  // gripper open, as `mtpbench env` holds it
  for (int i = 0; i < 5; ++i) {
    const auto r = env.Step(hold, /*render=*/false);
    std::printf("reward %.17g\n", r.reward);
  }
  for (const auto& name : mtp::policy::PolicyNames()) std::printf("policy %s\n", name.c_str());
  return 0;
}
