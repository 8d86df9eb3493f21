// A Fast DDS (eProsima, ROS 2's default middleware) peer of the sarcoach graph, built on the C++
// types fastddsgen generates from ros_types.idl. On the domain of ROS_DOMAIN_ID it subscribes to
// rt/scan and rt/odom (best effort, as ROS 2 sensor data) and rt/advice (reliable) with the ROS 2
// type names, answers each step once it has its scan, odometry and advice — as the learner does —
// with a geometry_msgs/TwistStamped on rt/cmd_vel stamped like the step (frame base_link: forward
// at SPEED m/s, no turn), and prints, as one JSON object, every step it saw
// ([sec, nanosec, rays, x, y, speed]), the advice it received ([sec, nanosec, step, regime,
// w_avoid + w_rec + w_exp, recommended count]) and how many steps it answered.
//
// usage: peer STEPS SPEED [SECONDS]
#include "ros_typesPubSubTypes.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

using namespace eprosima::fastdds::dds;
using Stamp = std::pair<int32_t, uint32_t>;

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: %s STEPS SPEED [SECONDS]\n", argv[0]);
        return 2;
    }
    const size_t steps = std::strtoul(argv[1], nullptr, 10);
    const double speed = std::strtod(argv[2], nullptr);
    const double seconds = argc > 3 ? std::strtod(argv[3], nullptr) : 60.0;
    const char* domain_env = std::getenv("ROS_DOMAIN_ID");
    const int domain = domain_env ? std::atoi(domain_env) : 0;

    DomainParticipantQos pqos = PARTICIPANT_QOS_DEFAULT;
    pqos.name("fastdds_peer");
    DomainParticipant* dp = DomainParticipantFactory::get_instance()->create_participant(domain, pqos);
    if (dp == nullptr) {
        std::fprintf(stderr, "fastdds peer: no participant on domain %d\n", domain);
        return 1;
    }
    TypeSupport scan_t(new sensor_msgs::msg::dds_::LaserScan_PubSubType());
    TypeSupport odom_t(new nav_msgs::msg::dds_::Odometry_PubSubType());
    TypeSupport advice_t(new sarcoach_msgs::msg::dds_::Advice_PubSubType());
    TypeSupport cmd_t(new geometry_msgs::msg::dds_::TwistStamped_PubSubType());
    for (TypeSupport* t : {&scan_t, &odom_t, &advice_t, &cmd_t}) {
        t->register_type(dp);
    }
    Topic* scan_topic = dp->create_topic("rt/scan", scan_t.get_type_name(), TOPIC_QOS_DEFAULT);
    Topic* odom_topic = dp->create_topic("rt/odom", odom_t.get_type_name(), TOPIC_QOS_DEFAULT);
    Topic* advice_topic = dp->create_topic("rt/advice", advice_t.get_type_name(), TOPIC_QOS_DEFAULT);
    Topic* cmd_topic = dp->create_topic("rt/cmd_vel", cmd_t.get_type_name(), TOPIC_QOS_DEFAULT);

    Subscriber* sub = dp->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
    DataReaderQos sensor = DATAREADER_QOS_DEFAULT;
    sensor.reliability().kind = BEST_EFFORT_RELIABILITY_QOS;
    sensor.history().kind = KEEP_LAST_HISTORY_QOS;
    sensor.history().depth = 100;
    DataReaderQos reliable = sensor;
    reliable.reliability().kind = RELIABLE_RELIABILITY_QOS;
    DataReader* scans = sub->create_datareader(scan_topic, sensor);
    DataReader* odoms = sub->create_datareader(odom_topic, sensor);
    DataReader* advices = sub->create_datareader(advice_topic, reliable);
    Publisher* pub = dp->create_publisher(PUBLISHER_QOS_DEFAULT);
    DataWriterQos wq = DATAWRITER_QOS_DEFAULT;
    wq.reliability().kind = RELIABLE_RELIABILITY_QOS;
    wq.history().kind = KEEP_LAST_HISTORY_QOS;
    wq.history().depth = 100;
    DataWriter* cmds = pub->create_datawriter(cmd_topic, wq);
    if (!scans || !odoms || !advices || !cmds) {
        std::fprintf(stderr, "fastdds peer: could not create the readers and the writer\n");
        return 1;
    }

    std::map<Stamp, size_t> seen_scan;
    std::map<Stamp, std::vector<double>> seen_odom;
    std::map<Stamp, std::string> seen_advice;
    std::set<Stamp> answered;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    SampleInfo info;
    while (answered.size() < steps && std::chrono::steady_clock::now() < deadline) {
        sensor_msgs::msg::dds_::LaserScan_ s;
        while (scans->take_next_sample(&s, &info) == ReturnCode_t::RETCODE_OK) {
            if (info.valid_data) {
                seen_scan[{s.header().stamp().sec(), s.header().stamp().nanosec()}] = s.ranges().size();
            }
        }
        nav_msgs::msg::dds_::Odometry_ o;
        while (odoms->take_next_sample(&o, &info) == ReturnCode_t::RETCODE_OK) {
            if (info.valid_data) {
                const auto& p = o.pose().pose().position();
                seen_odom[{o.header().stamp().sec(), o.header().stamp().nanosec()}] = {p.x(), p.y(), o.twist().twist().linear().x()};
            }
        }
        sarcoach_msgs::msg::dds_::Advice_ a;
        while (advices->take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
            if (info.valid_data) {
                char buf[160];
                std::snprintf(buf, sizeof buf, "[%d, %u, %u, %u, %.17g, %zu]", a.header().stamp().sec(), a.header().stamp().nanosec(), a.step(), unsigned(a.regime()),
                              a.w_avoid() + a.w_rec() + a.w_exp(), a.recommended().size());
                seen_advice[{a.header().stamp().sec(), a.header().stamp().nanosec()}] = buf;
            }
        }
        for (const auto& [k, rays] : seen_scan) {
            (void)rays;
            if (seen_odom.count(k) && seen_advice.count(k) && !answered.count(k)) {
                geometry_msgs::msg::dds_::TwistStamped_ c;
                c.header().stamp().sec(k.first);
                c.header().stamp().nanosec(k.second);
                c.header().frame_id("base_link");
                c.twist().linear().x(speed);
                cmds->write(&c);
                answered.insert(k);
            }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    std::string out = "{\"steps\": [";
    bool first = true;
    for (const auto& [k, rays] : seen_scan) {
        auto it = seen_odom.find(k);
        if (it == seen_odom.end()) continue;
        char buf[200];
        std::snprintf(buf, sizeof buf, "%s[%d, %u, %zu, %.17g, %.17g, %.17g]", first ? "" : ", ", k.first, k.second, rays, it->second[0], it->second[1], it->second[2]);
        out += buf;
        first = false;
    }
    out += "], \"advice\": [";
    first = true;
    for (const auto& [k, a] : seen_advice) {
        out += (first ? "" : ", ") + a;
        first = false;
    }
    out += "], \"answered\": " + std::to_string(answered.size()) + "}";
    std::printf("%s\n", out.c_str());
    // Give the last commands time to reach the simulator before the participant goes.
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    dp->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(dp);
    return 0;
}
