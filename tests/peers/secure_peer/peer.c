/* An enrolled peer of another DDS implementation (Eclipse Cyclone DDS, Debian's C library with its
 * DDS Security plugins) for the interoperability test under DDS Security. Its security settings
 * come from CYCLONEDDS_URI (identity, permissions and governance of a sarcoach keystore enclave).
 *
 * On ROS_DOMAIN_ID it reads rt/scan (sensor_msgs/LaserScan, best effort) and answers every new
 * step with a geometry_msgs/TwistStamped on rt/cmd_vel (reliable; frame base_link, forward at
 * SPEED m/s, no turn) stamped like the step, so that a lockstep simulator advances; after STEPS
 * answered steps, or SECONDS, it prints {"steps": N, "rays": R, "answered": A} and exits.
 *
 * usage: peer STEPS SPEED SECONDS
 */
#include <dds/dds.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "peer_types.h"

#define MAX_SAMPLES 64

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int fail(const char *what, dds_return_t rc) {
  fprintf(stderr, "peer: %s: %s\n", what, dds_strretcode(rc));
  return 1;
}

int main(int argc, char **argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: peer STEPS SPEED SECONDS\n");
    return 2;
  }
  const long steps = strtol(argv[1], NULL, 10);
  const double speed = strtod(argv[2], NULL);
  const double seconds = strtod(argv[3], NULL);
  const char *dom = getenv("ROS_DOMAIN_ID");
  const dds_domainid_t domain = dom ? (dds_domainid_t)strtoul(dom, NULL, 10) : 0;

  dds_entity_t dp = dds_create_participant(domain, NULL, NULL);
  if (dp < 0) return fail("participant (check the Security section of CYCLONEDDS_URI)", dp);
  dds_entity_t scan_t = dds_create_topic(dp, &sensor_msgs_msg_dds__LaserScan__desc, "rt/scan", NULL, NULL);
  dds_entity_t cmd_t = dds_create_topic(dp, &geometry_msgs_msg_dds__TwistStamped__desc, "rt/cmd_vel", NULL, NULL);
  if (scan_t < 0) return fail("topic rt/scan", scan_t);
  if (cmd_t < 0) return fail("topic rt/cmd_vel", cmd_t);

  dds_qos_t *sensor = dds_create_qos();
  dds_qset_reliability(sensor, DDS_RELIABILITY_BEST_EFFORT, 0);
  dds_qset_history(sensor, DDS_HISTORY_KEEP_LAST, 1000);
  dds_qos_t *reliable = dds_create_qos();
  dds_qset_reliability(reliable, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(reliable, DDS_HISTORY_KEEP_LAST, 1000);
  dds_entity_t reader = dds_create_reader(dp, scan_t, sensor, NULL);
  dds_entity_t writer = dds_create_writer(dp, cmd_t, reliable, NULL);
  if (reader < 0) return fail("reader rt/scan (not allowed by the permissions?)", reader);
  if (writer < 0) return fail("writer rt/cmd_vel (not allowed by the permissions?)", writer);
  dds_delete_qos(sensor);
  dds_delete_qos(reliable);

  void *samples[MAX_SAMPLES] = {NULL};
  dds_sample_info_t infos[MAX_SAMPLES];
  long seen = 0, answered = 0;
  uint32_t rays = 0;
  int32_t last_sec = -1;
  uint32_t last_nsec = 0;
  const double deadline = now_s() + seconds;
  while (answered < steps && now_s() < deadline) {
    dds_return_t n = dds_take(reader, samples, infos, MAX_SAMPLES, MAX_SAMPLES);
    for (dds_return_t i = 0; i < n; i++) {
      if (!infos[i].valid_data) continue;
      const sensor_msgs_msg_dds__LaserScan_ *s = samples[i];
      const builtin_interfaces_msg_dds__Time_ t = s->header.stamp;
      if (t.sec == last_sec && t.nanosec == last_nsec) continue; /* a republished step */
      last_sec = t.sec;
      last_nsec = t.nanosec;
      seen++;
      rays = s->ranges._length;
      geometry_msgs_msg_dds__TwistStamped_ cmd = {
          .header = {.stamp = t, .frame_id = "base_link"},
          .twist = {.linear = {.x = speed, .y = 0.0, .z = 0.0}, .angular = {.x = 0.0, .y = 0.0, .z = 0.0}},
      };
      dds_return_t rc = dds_write(writer, &cmd);
      if (rc < 0) return fail("write rt/cmd_vel", rc);
      answered++;
    }
    if (n > 0) dds_return_loan(reader, samples, n);
    dds_sleepfor(DDS_MSECS(1));
  }
  printf("{\"steps\": %ld, \"rays\": %u, \"answered\": %ld}\n", seen, rays, answered);
  fflush(stdout);
  /* Let the last command leave before the writer goes. */
  dds_sleepfor(DDS_MSECS(300));
  dds_delete(dp);
  return 0;
}
