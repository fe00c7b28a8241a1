// The serial HIL protocol's C++ side (include/crane_servo/wire/, docs/serial_protocol.md):
// round trips of every message, frame sizes, resynchronisation, and that bit errors on the
// encoded frame bytes (COBS layer included) never yield a message that was not sent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <unordered_set>
#include <vector>

#include "crane_servo/wire.hpp"

namespace w = crane_servo::wire;

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes frame(const w::Message& m) {
    std::uint8_t buf[w::kMaxEncodedFrame];
    const std::size_t n = w::encode_frame(m, buf, sizeof buf);
    return Bytes(buf, buf + n);
}
Bytes raw(const w::Message& m) {
    std::uint8_t buf[w::kMaxRawFrame];
    const std::size_t n = w::encode_raw(m, buf, sizeof buf);
    return Bytes(buf, buf + n);
}
std::vector<w::Message> feed(w::FrameReader& r, const Bytes& bytes) {
    std::vector<w::Message> out;
    w::Message m;
    for (std::uint8_t b : bytes) {
        if (r.push(b, &m)) {
            out.push_back(m);
        }
    }
    return out;
}
float nan_with_payload() {
    const std::uint32_t bits = 0x7FC01234u;
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}

// One message of every type, with values at the edges of their fields.
std::vector<w::Message> samples() {
    std::vector<w::Message> v;
    w::Message m{};
    m.seq = 0xFFFFu;
    m.type = w::MsgType::kHelloRequest;
    v.push_back(m);
    m.type = w::MsgType::kTelemetryRequest;
    m.seq = 0u;
    v.push_back(m);
    m.type = w::MsgType::kHelloReply;
    m.seq = 1u;
    m.body.hello_reply = w::HelloReply{1u, 2u, 3u, 10000u, 25000000u, 0xFEDCBA9876543210ull,
                                       {1.0e-5f, -2.5e-6f, 1.5339808e-3f},
                                       {'m', 'p', 's', '2', '-', 'a', 'n', '3', '8', '6', 0, 0,
                                        0, 0, 0, '\xff'}};
    v.push_back(m);
    m.type = w::MsgType::kReset;
    m.seq = 2u;
    m.body.reset = w::Reset{0.05f, 0.25f, 0xFFFFFFFFu, 1u};
    v.push_back(m);
    m.type = w::MsgType::kStartMove;
    m.seq = 3u;
    m.body.start_move = w::StartMove{-0.0f, nan_with_payload(), 255u};
    v.push_back(m);
    m.type = w::MsgType::kMeasurement;
    m.seq = 0x1234u;
    m.body.measurement = w::Measurement{{std::numeric_limits<std::int32_t>::min(), -1,
                                         std::numeric_limits<std::int32_t>::max()}};
    v.push_back(m);
    m.type = w::MsgType::kAck;
    m.seq = 5u;
    m.body.ack = w::Ack{0x03u, w::kAckLinkFault, 0xBEEFu, w::kFaultLinkWatchdog | 8u};
    v.push_back(m);
    m.type = w::MsgType::kCommand;
    m.seq = 6u;
    m.body.command = w::Command{{24.0f, -std::numeric_limits<float>::infinity()}, 0xFFFFFFFFu,
                                512u, 0xFFFFu, 0x1234u, 7u, 2u};
    v.push_back(m);
    m.type = w::MsgType::kTelemetry;
    m.seq = 7u;
    m.body.telemetry = w::Telemetry{1u, 0x400u, {1u, 2u, 3u, 4u, 5u}, 6u, 7u, 8u, 9u,
                                    0xFFFFFFFFu};
    v.push_back(m);
    return v;
}

}  // namespace

TEST(WireCrc, Crc32cCheckValue) {
    // The catalogue's check value of CRC-32/ISCSI over "123456789".
    constexpr std::uint8_t kCheck[9] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    static_assert(w::crc32c(kCheck, 9) == 0xE3069283u, "CRC-32C check value");
    // RFC 3720 B.4: 32 bytes of zeros -> 0x8A9136AA.
    const std::uint8_t zeros[32] = {};
    EXPECT_EQ(w::crc32c(zeros, 32), 0x8A9136AAu);
}

TEST(WireCobs, KnownEncodings) {
    // Cheshire & Baker's examples.
    const std::uint8_t a[] = {0x00};
    const std::uint8_t b[] = {0x11, 0x22, 0x00, 0x33};
    const std::uint8_t c[] = {0x11, 0x00, 0x00, 0x00};
    std::uint8_t out[16];
    ASSERT_EQ(w::cobs_encode(a, 1, out, sizeof out), 2u);
    EXPECT_EQ(Bytes(out, out + 2), (Bytes{0x01, 0x01}));
    ASSERT_EQ(w::cobs_encode(b, 4, out, sizeof out), 5u);
    EXPECT_EQ(Bytes(out, out + 5), (Bytes{0x03, 0x11, 0x22, 0x02, 0x33}));
    ASSERT_EQ(w::cobs_encode(c, 4, out, sizeof out), 5u);
    EXPECT_EQ(Bytes(out, out + 5), (Bytes{0x02, 0x11, 0x01, 0x01, 0x01}));
    EXPECT_EQ(w::cobs_encode(b, 4, out, 4), 0u);  // does not fit
}

TEST(WireMessages, FrameSizesOfTheSpec) {
    // docs/serial_protocol.md, "Sizes": encoded bytes including the delimiter.
    const std::vector<w::Message> s = samples();
    const std::size_t expected[] = {10, 10, 58, 26, 22, 22, 18, 32, 58};
    for (std::size_t i = 0; i < s.size(); ++i) {
        EXPECT_EQ(frame(s[i]).size(), expected[i]) << "type " << int(s[i].type);
    }
    EXPECT_EQ(w::kMaxEncodedFrame, 58u);
}

TEST(WireMessages, EveryTypeRoundTripsByteExact) {
    for (const w::Message& m : samples()) {
        w::FrameReader r;
        const Bytes f = frame(m);
        ASSERT_EQ(std::count(f.begin(), f.end(), 0), 1) << "only the delimiter is 0x00";
        const std::vector<w::Message> got = feed(r, f);
        ASSERT_EQ(got.size(), 1u);
        EXPECT_EQ(got[0].type, m.type);
        EXPECT_EQ(got[0].seq, m.seq);
        EXPECT_EQ(raw(got[0]), raw(m));  // every field, NaN payloads and -0 included
    }
    // Spot-check decoded fields against the values sent (not only the re-encoding).
    w::FrameReader r;
    const std::vector<w::Message> got = feed(r, frame(samples()[5]));
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].body.measurement.counts[0], std::numeric_limits<std::int32_t>::min());
    EXPECT_EQ(got[0].body.measurement.counts[1], -1);
    const std::vector<w::Message> cmd = feed(r, frame(samples()[7]));
    ASSERT_EQ(cmd.size(), 1u);
    EXPECT_EQ(cmd[0].body.command.u[0], 24.0f);
    EXPECT_TRUE(std::isinf(cmd[0].body.command.u[1]));
    EXPECT_EQ(cmd[0].body.command.echo_seq, 0x1234u);
}

TEST(WireReader, ResyncAfterGarbageLostByteAndResetMidFrame) {
    const std::vector<w::Message> s = samples();
    const Bytes a = frame(s[5]), b = frame(s[7]);
    w::FrameReader r;
    // Garbage without a zero, then a delimiter: one discarded frame, then a clean one.
    Bytes stream = {0x13, 0x37, 0xFF, 0x42, 0x00};
    stream.insert(stream.end(), a.begin(), a.end());
    EXPECT_EQ(feed(r, stream).size(), 1u);
    EXPECT_EQ(r.stats().resyncs(), 1u);
    // A lost byte: that frame is dropped (CRC or COBS), the next one is read.
    Bytes lost(a.begin(), a.end());
    lost.erase(lost.begin() + 7);
    lost.insert(lost.end(), b.begin(), b.end());
    std::vector<w::Message> got = feed(r, lost);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(raw(got[0]), raw(s[7]));
    // Sender reset mid-frame: half a frame, the restarted sender's 0x00, a whole frame.
    Bytes reset(a.begin(), a.begin() + 9);
    reset.push_back(w::kDelimiter);
    reset.insert(reset.end(), b.begin(), b.end());
    got = feed(r, reset);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(raw(got[0]), raw(s[7]));
    EXPECT_EQ(r.stats().resyncs(), 3u);
    // Back to back, with extra delimiters between (empty frames are not errors).
    Bytes many;
    for (const w::Message& m : s) {
        const Bytes f = frame(m);
        many.insert(many.end(), f.begin(), f.end());
        many.push_back(0x00);
    }
    EXPECT_EQ(feed(r, many).size(), s.size());
    EXPECT_EQ(r.stats().resyncs(), 3u);
}

TEST(WireReader, OversizeAndMalformedFramesAreCounted) {
    w::FrameReader r;
    Bytes big(300, 0x01);  // a COBS stream of zeros, far longer than any frame
    big.push_back(0x00);
    EXPECT_TRUE(feed(r, big).empty());
    EXPECT_EQ(r.stats().oversize, 1u);
    // A valid CRC over an unknown type, a wrong length, a reserved byte: malformed.
    std::uint8_t rawf[w::kMaxRawFrame];
    const auto send_raw = [&](std::size_t n) {
        w::put_u32(rawf + n, w::crc32c(rawf, n));
        std::uint8_t enc[w::kMaxEncodedFrame + 4];
        const std::size_t e = w::cobs_encode(rawf, n + 4, enc, sizeof enc);
        Bytes f(enc, enc + e);
        f.push_back(0);
        return feed(r, f).size();
    };
    const Bytes reset = raw(samples()[3]);
    std::memcpy(rawf, reset.data(), reset.size());
    rawf[1] = 0x7E;  // unknown type
    EXPECT_EQ(send_raw(reset.size() - 4), 0u);
    rawf[1] = static_cast<std::uint8_t>(w::MsgType::kReset);
    EXPECT_EQ(send_raw(reset.size() - 5), 0u);  // one payload byte short
    rawf[4 + 14] = 1u;                          // reserved byte of Reset
    EXPECT_EQ(send_raw(reset.size() - 4), 0u);
    EXPECT_EQ(r.stats().malformed, 3u);
    rawf[4 + 14] = 0u;
    rawf[0] = 2u;  // another version: refused, except for the frozen hello
    EXPECT_EQ(send_raw(reset.size() - 4), 0u);
    EXPECT_EQ(r.stats().bad_version, 1u);
    EXPECT_EQ(send_raw(reset.size() - 4 - 1 + 1), 0u);
    EXPECT_EQ(r.stats().frames_ok, 0u);
    rawf[1] = static_cast<std::uint8_t>(w::MsgType::kHelloRequest);
    EXPECT_EQ(send_raw(4), 1u);
}

namespace {

// Feeds `corrupt` then a clean frame of another message. False if any message other than the
// clean one came out (a corrupt frame yielded a message), or if the clean one did not come
// out although the corrupt frame's delimiter was intact (the reader failed to resync).
bool only_clean_follows(const Bytes& corrupt, const Bytes& clean, const Bytes& clean_raw,
                        bool delimiter_intact) {
    w::FrameReader r;
    w::Message m;
    bool ok = true;
    for (std::uint8_t b : corrupt) {
        if (r.push(b, &m)) {
            ok = false;
        }
    }
    int clean_seen = 0;
    for (std::uint8_t b : clean) {
        if (r.push(b, &m)) {
            ok = ok && raw(m) == clean_raw;
            ++clean_seen;
        }
    }
    return ok && (!delimiter_intact || clean_seen == 1);
}

}  // namespace

TEST(WireBitErrors, EveryOneAndTwoBitErrorInEveryFrameTypeIsDetected) {
    const std::vector<w::Message> s = samples();
    w::Message follow = s[5];
    follow.seq = 0x5555u;
    const Bytes clean = frame(follow), clean_raw = raw(follow);
    std::size_t patterns = 0;
    for (const w::Message& m : s) {
        const Bytes f = frame(m);
        const std::size_t nbits = f.size() * 8u;  // the delimiter included
        for (std::size_t i = 0; i < nbits; ++i) {
            Bytes c = f;
            c[i / 8] ^= static_cast<std::uint8_t>(1u << (i % 8));
            ASSERT_TRUE(only_clean_follows(c, clean, clean_raw, i / 8 != f.size() - 1))
                << "type " << int(m.type) << " bit " << i;
            ++patterns;
            for (std::size_t j = i + 1; j < nbits; ++j) {
                Bytes d = c;
                d[j / 8] ^= static_cast<std::uint8_t>(1u << (j % 8));
                ASSERT_TRUE(only_clean_follows(d, clean, clean_raw,
                                               i / 8 != f.size() - 1 && j / 8 != f.size() - 1))
                    << "type " << int(m.type) << " bits " << i << "," << j;
                ++patterns;
            }
        }
    }
    // Every pattern of every frame: sum of n (n + 1) / 2 over the 9 frames (n = 8 x bytes of
    // 10, 10, 58, 26, 22, 22, 18, 32, 58), 318 464 in all.
    EXPECT_EQ(patterns, 318464u);
}

TEST(WireBitErrors, ThreeBitErrorsInAMillionRandomPatternsAreDetected) {
    const std::vector<w::Message> s = samples();
    w::Message follow = s[7];
    follow.seq = 0x5555u;
    const Bytes clean = frame(follow), clean_raw = raw(follow);
    std::mt19937_64 rng(20261216u);
    constexpr int kPatterns = 1000000;
    for (int k = 0; k < kPatterns; ++k) {
        const Bytes f = frame(s[static_cast<std::size_t>(k) % s.size()]);
        const std::size_t nbits = f.size() * 8u;
        std::size_t bit[3];
        do {
            for (std::size_t& b : bit) {
                b = static_cast<std::size_t>(rng() % nbits);
            }
        } while (bit[0] == bit[1] || bit[1] == bit[2] || bit[0] == bit[2]);
        Bytes c = f;
        for (std::size_t b : bit) {
            c[b / 8] ^= static_cast<std::uint8_t>(1u << (b % 8));
        }
        const bool intact = c.back() == 0u;
        ASSERT_TRUE(only_clean_follows(c, clean, clean_raw, intact)) << "pattern " << k;
    }
}

TEST(WireBitErrors, Crc32cHasHammingDistanceSixAtTheLongestFrame) {
    // Koopman's tables give CRC-32C HD = 6 up to 5243 data bits; check it at our longest
    // frame (416 data + 32 CRC bits): no error pattern of weight 2..5 has a zero syndrome.
    // The syndrome of a bit is the CRC register change it causes (CRC-32C is affine).
    constexpr std::size_t kData = w::kMaxRawFrame - w::kCrcSize;
    constexpr std::size_t kBits = 8u * w::kMaxRawFrame;
    std::uint8_t zero[kData] = {};
    const std::uint32_t base = w::crc32c(zero, kData);
    std::vector<std::uint32_t> syn(kBits);
    for (std::size_t i = 0; i < kBits; ++i) {
        if (i < 8u * kData) {
            std::uint8_t d[kData] = {};
            d[i / 8] = static_cast<std::uint8_t>(1u << (i % 8));
            syn[i] = w::crc32c(d, kData) ^ base;
        } else {
            syn[i] = 1u << (i - 8u * kData);  // a flipped CRC bit, as read little-endian
        }
    }
    std::unordered_set<std::uint32_t> singles(syn.begin(), syn.end());
    ASSERT_EQ(singles.size(), kBits);  // weight 2: distinct syndromes
    ASSERT_EQ(singles.count(0u), 0u);  // weight 1
    std::unordered_set<std::uint32_t> pairs;
    pairs.reserve(kBits * kBits / 2);
    for (std::size_t i = 0; i < kBits; ++i) {
        for (std::size_t j = i + 1; j < kBits; ++j) {
            const std::uint32_t p = syn[i] ^ syn[j];
            ASSERT_EQ(singles.count(p), 0u) << "weight-3 undetected";
            ASSERT_TRUE(pairs.insert(p).second) << "weight-4 undetected";
        }
    }
    // Weight 5: a triple equal to a pair. Even-weight polynomial (x + 1 divides it): every odd
    // weight is detected, so this is a check of the factor, over all C(448, 3) triples.
    std::size_t triples = 0;
    for (std::size_t i = 0; i < kBits; ++i) {
        for (std::size_t j = i + 1; j < kBits; ++j) {
            const std::uint32_t ij = syn[i] ^ syn[j];
            for (std::size_t k = j + 1; k < kBits; ++k) {
                ASSERT_EQ(pairs.count(ij ^ syn[k]), 0u) << "weight-5 undetected";
                ++triples;
            }
        }
    }
    EXPECT_EQ(triples, kBits * (kBits - 1) * (kBits - 2) / 6);
}

TEST(WireConfigHash, TheEnhancedModeAndItsGainsAreHashedThePapersModeAsBefore) {
    cs_config_d paper{};
    paper.ts = 0.01;
    const std::uint64_t h_paper = crane_servo::wire::config_hash(paper);
    cs_config_d stray = paper;  // enhanced gains are unused, so unhashed, in the paper's mode
    stray.enhanced.k_angle = 1.0;
    EXPECT_EQ(crane_servo::wire::config_hash(stray), h_paper);
    cs_config_d enhanced = paper;
    enhanced.mode = CS_MODE_ENHANCED;
    const std::uint64_t h_enhanced = crane_servo::wire::config_hash(enhanced);
    EXPECT_NE(h_enhanced, h_paper);
    enhanced.enhanced.dist_max = 1.0;
    EXPECT_NE(crane_servo::wire::config_hash(enhanced), h_enhanced);
}
