/* mock_arm_node's step with no Python: what the middleware costs a step on this machine (bench/mock_floor.py).

   Every period: sleep to the next one, take every raw velocity_controller/commands message (rcl, serialized),
   integrate the latest rates with the hard stops, publish joint_states as raw CDR bytes.  The same topics,
   QoS (reliable, depth 10) and message layouts as mock_arm_node; nothing else (no services, no parameters).

   usage: mock_floor RATE SECONDS WARMUP NAME LOWER UPPER START [NAME LOWER UPPER START ...]
   prints: "steps S commands C cpu_seconds X" for the SECONDS after WARMUP, the whole process's CPU. */
#include <rcl/error_handling.h>
#include <rcl/rcl.h>
#include <rmw/serialized_message.h>
#include <sensor_msgs/msg/joint_state.h>
#include <std_msgs/msg/float64_multi_array.h>

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#define MAX_JOINTS 32
#define CDR_HEADER 4 /* 00 01 00 00: plain CDR, little endian; alignment counts from after it */

static unsigned char joint_states[8192];
static size_t size;

static void pad(size_t alignment) {
  while ((size - CDR_HEADER) % alignment) joint_states[size++] = 0;
}

static void put_u32(uint32_t value) {
  pad(4);
  memcpy(joint_states + size, &value, 4);
  size += 4;
}

static void put_string(const char *text) {
  uint32_t length = (uint32_t)strlen(text) + 1;
  put_u32(length);
  memcpy(joint_states + size, text, length);
  size += length;
}

/* a float64 sequence of n zeros; returns where its values start */
static size_t put_doubles(uint32_t n) {
  put_u32(n);
  if (n == 0) return 0;
  pad(8);
  size_t start = size;
  memset(joint_states + size, 0, 8 * n);
  size += 8 * n;
  return start;
}

static double seconds_of(struct timeval t) { return t.tv_sec + t.tv_usec * 1e-6; }

int main(int argc, char **argv) {
  if (argc < 8 || (argc - 4) % 4 || (argc - 4) / 4 > MAX_JOINTS) {
    fprintf(stderr, "usage: %s RATE SECONDS WARMUP NAME LOWER UPPER START [...]\n", argv[0]);
    return 2;
  }
  double rate = atof(argv[1]), seconds = atof(argv[2]), warmup = atof(argv[3]);
  int n = (argc - 4) / 4;
  double lower[MAX_JOINTS], upper[MAX_JOINTS], q[MAX_JOINTS], v[MAX_JOINTS], w[MAX_JOINTS] = {0};

  rcl_allocator_t allocator = rcl_get_default_allocator();
  rcl_init_options_t init_options = rcl_get_zero_initialized_init_options();
  rcl_context_t context = rcl_get_zero_initialized_context();
  rcl_node_t node = rcl_get_zero_initialized_node();
  rcl_node_options_t node_options = rcl_node_get_default_options();
  rcl_subscription_t commands = rcl_get_zero_initialized_subscription();
  rcl_subscription_options_t subscription_options = rcl_subscription_get_default_options();
  rcl_publisher_t publisher = rcl_get_zero_initialized_publisher();
  rcl_publisher_options_t publisher_options = rcl_publisher_get_default_options();
  if (rcl_init_options_init(&init_options, allocator) || rcl_init(0, NULL, &init_options, &context) ||
      rcl_node_init(&node, "mock_floor", "", &context, &node_options) ||
      rcl_subscription_init(&commands, &node, ROSIDL_GET_MSG_TYPE_SUPPORT(std_msgs, msg, Float64MultiArray),
                            "velocity_controller/commands", &subscription_options) ||
      rcl_publisher_init(&publisher, &node, ROSIDL_GET_MSG_TYPE_SUPPORT(sensor_msgs, msg, JointState),
                         "joint_states", &publisher_options)) {
    fprintf(stderr, "rcl: %s\n", rcl_get_error_string().str);
    return 1;
  }

  /* sensor_msgs/JointState: stamp, frame "", the names, n positions, n velocities, no efforts */
  memcpy(joint_states, "\x00\x01\x00\x00", CDR_HEADER);
  size = CDR_HEADER + 8;
  put_string("");
  put_u32((uint32_t)n);
  for (int i = 0; i < n; ++i) {
    put_string(argv[4 + 4 * i]);
    lower[i] = atof(argv[5 + 4 * i]);
    upper[i] = atof(argv[6 + 4 * i]);
    q[i] = atof(argv[7 + 4 * i]);
  }
  size_t positions = put_doubles((uint32_t)n), velocities = put_doubles((uint32_t)n);
  put_doubles(0);
  rcl_serialized_message_t out = rmw_get_zero_initialized_serialized_message();
  out.buffer = joint_states;
  out.buffer_length = size;
  out.buffer_capacity = sizeof joint_states;
  out.allocator = allocator;
  rcl_serialized_message_t in = rmw_get_zero_initialized_serialized_message();
  if (rmw_serialized_message_init(&in, 1024, &allocator)) return 1;

  /* Float64MultiArray with an empty layout (as every command sender writes it): the data after 16 bytes */
  const size_t data_count = CDR_HEADER + 8, data = CDR_HEADER + 16;
  long period = (long)(1e9 / rate), warm = (long)(warmup * rate), total = (long)(seconds * rate);
  long steps = 0, taken = 0;
  double dt = 1.0 / rate;
  struct timespec due;
  struct rusage start, end;
  clock_gettime(CLOCK_MONOTONIC, &due);
  for (long k = 0; k < warm + total; ++k) {
    if (k == warm) getrusage(RUSAGE_SELF, &start);
    due.tv_nsec += period;
    if (due.tv_nsec >= 1000000000L) {
      due.tv_nsec -= 1000000000L;
      due.tv_sec += 1;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &due, NULL);
    rmw_message_info_t info;
    while (rcl_take_serialized_message(&commands, &in, &info, NULL) == RCL_RET_OK) {
      uint32_t count;
      memcpy(&count, in.buffer + data_count, 4);
      if (count == (uint32_t)n && in.buffer_length >= data + 8 * (size_t)n) {
        memcpy(w, in.buffer + data, 8 * (size_t)n);
        taken += k >= warm;
      }
    }
    for (int i = 0; i < n; ++i) {
      double p = q[i] + w[i] * dt;
      p = p < lower[i] ? lower[i] : p > upper[i] ? upper[i] : p;
      v[i] = (p - q[i]) / dt;
      q[i] = p;
    }
    memcpy(joint_states + positions, q, 8 * (size_t)n); /* the doubles are 4 bytes off 8-byte alignment */
    memcpy(joint_states + velocities, v, 8 * (size_t)n);
    struct timespec now;
    clock_gettime(CLOCK_REALTIME, &now);
    int32_t sec = (int32_t)now.tv_sec;
    uint32_t nanosec = (uint32_t)now.tv_nsec;
    memcpy(joint_states + CDR_HEADER, &sec, 4);
    memcpy(joint_states + CDR_HEADER + 4, &nanosec, 4);
    if (rcl_publish_serialized_message(&publisher, &out, NULL)) return 1;
    steps += k >= warm;
  }
  getrusage(RUSAGE_SELF, &end);
  double cpu = seconds_of(end.ru_utime) - seconds_of(start.ru_utime) + seconds_of(end.ru_stime) -
               seconds_of(start.ru_stime);
  printf("steps %ld commands %ld cpu_seconds %.6f\n", steps, taken, cpu);
  return 0;
}
