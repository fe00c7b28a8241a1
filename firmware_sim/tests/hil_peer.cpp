/*
 * A scripted host for the POSIX firmware's HIL mode (`crane_servo_fw --hil`): it starts the
 * firmware on a link (stdin/stdout pipes, or the pty the firmware publishes), speaks the
 * serial protocol with the wire headers (include/crane_servo/wire/) and checks what comes
 * back against the same controller run in this process (the firmware's controller port,
 * library crane_servo_ctl): the link must carry the controller exactly.
 *
 *   hil_peer <crane_servo_fw> stdio|pty
 *   hil_peer --qemu <qemu-system-arm> <machine> <crane_servo_fw.elf> [icount]
 *
 * stdio: hello reply; reset and start-move acks; one measurement -> one command, bit for bit
 * the in-process step; a corrupt frame (one bit flipped) gets no reply and does not step
 * the controller; a retransmitted measurement gets the same command and no second step;
 * the cut link: no measurement -> 0 V, the latched link fault in an unsolicited telemetry
 * frame within 1.5 samples of the last measurement (+ scheduling slack); measurements and
 * moves refused with the fault until a reset clears it; end of input -> exit 0.
 * pty: the path file, hello, one step, hang-up -> exit 0.
 * --qemu: the stdio session against a Cortex-M image on QEMU's UART0 (the peer listens on
 * 127.0.0.1); bit for bit when the image's scalar is the peer's, the trip's timing only
 * without -icount (with it, the firmware's clock is virtual).
 * Bounded: every read has a timeout, alarm() ends a stuck run.
 */
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "controller_port.hpp"
#include "crane_servo/wire/config_hash.hpp"
#include "crane_servo/wire/frame_reader.hpp"
#include "crane_servo/wire/frame_writer.hpp"
#include "crane_servo_gains.h"
#include "seq_order.hpp"

namespace wire = crane_servo::wire;

namespace {

int g_failures = 0;
void expect(bool ok, const char* what) {
    std::printf("%s: %s\n", ok ? "ok  " : "FAIL", what);
    if (!ok) {
        ++g_failures;
    }
}

double now_ms() {
    timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

struct Link {
    int rfd = -1, wfd = -1;
    pid_t pid = -1;
    wire::FrameReader reader;
    wire::FrameWriter writer;

    void send_bytes(const std::uint8_t* p, std::size_t n) {
        while (n > 0) {
            const ssize_t w = write(wfd, p, n);
            if (w <= 0) {
                std::perror("hil_peer: write");
                std::exit(2);
            }
            p += w;
            n -= static_cast<std::size_t>(w);
        }
    }
    /* Encodes m with the next seq; returns the bytes sent in *frame (for corruption/resend). */
    std::size_t send(wire::Message& m, std::uint8_t* frame = nullptr) {
        std::uint8_t buf[wire::kMaxEncodedFrame];
        const std::size_t n = writer.write(m, buf, sizeof buf);
        if (frame != nullptr) {
            std::memcpy(frame, buf, n);
        }
        send_bytes(buf, n);
        return n;
    }
    /* The next valid frame within timeout_ms; false on timeout or end of stream. */
    bool recv(wire::Message* m, double timeout_ms) {
        const double end = now_ms() + timeout_ms;
        for (;;) {
            std::uint8_t b;
            pollfd p{rfd, POLLIN, 0};
            const double left = end - now_ms();
            if (left <= 0 || poll(&p, 1, static_cast<int>(left) + 1) <= 0) {
                return false;
            }
            if (read(rfd, &b, 1) != 1) {
                return false;
            }
            if (reader.push(b, m)) {
                return true;
            }
        }
    }
};

wire::Message make(wire::MsgType t) {
    wire::Message m{};
    m.type = t;
    return m;
}

wire::Message measurement(std::int32_t x, std::int32_t l, std::int32_t theta) {
    wire::Message m = make(wire::MsgType::kMeasurement);
    m.body.measurement.counts[0] = x;
    m.body.measurement.counts[1] = l;
    m.body.measurement.counts[2] = theta;
    return m;
}

std::uint32_t bits(float v) {
    std::uint32_t b;
    std::memcpy(&b, &v, 4);
    return b;
}

/* The in-process twin: the same port, reset and moved like the firmware. */
struct Twin {
    fw::Position x0{}, l0{};
    void reset(float x, float l) {
        x0 = fw::position_from_float(x);
        l0 = fw::position_from_float(l);
        fw::reset(x0, l0);
    }
    void step(const std::int32_t* k, float u[2]) {
        fw::Voltage v[2];
        fw::step(fw::position_from_counts(k[0], 0) + x0, fw::position_from_counts(k[1], 1) + l0,
                 fw::angle_from_counts(k[2]), v);
        u[0] = fw::to_float(v[0]);
        u[1] = fw::to_float(v[1]);
    }
};

pid_t spawn(const char* fw, const char* link, int in_fd, int out_fd) {
    const pid_t pid = fork();
    if (pid == 0) {
        if (in_fd >= 0) {
            dup2(in_fd, 0);
        }
        if (out_fd >= 0) {
            dup2(out_fd, 1);
        }
        for (int fd = 3; fd < 64; ++fd) {
            close(fd); /* the peer's ends of the pipes: the firmware must see end of input */
        }
        execl(fw, fw, "--hil", "--link", link, static_cast<char*>(nullptr));
        std::perror("hil_peer: exec");
        _exit(127);
    }
    return pid;
}

int wait_exit(pid_t pid, double timeout_ms) {
    const double end = now_ms() + timeout_ms;
    int status = 0;
    while (now_ms() < end) {
        if (waitpid(pid, &status, WNOHANG) == pid) {
            return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        }
        usleep(2000);
    }
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    return -1;
}

/* What the firmware under test is. */
struct Target {
    const char* board;
    std::uint32_t cycle_hz;
    bool wall_clock; /* its clock is the host's (POSIX, QEMU without -icount): timing checked */
    double patience = 1.0; /* factor on the waits for replies that must come (QEMU: slower) */
};
/* The in-process twin runs the peer's own scalar (this build's controller port); commands
 * are compared bit for bit when the firmware's scalar is the same. */
bool g_compare = true;
double g_patience = 1.0;
#if defined(CRANE_SERVO_FW_SCALAR_FIXED)
constexpr wire::Scalar kPeerScalar = wire::Scalar::kFixed;
#elif defined(CRANE_SERVO_FW_SCALAR_DOUBLE)
constexpr wire::Scalar kPeerScalar = wire::Scalar::kDouble;
#else
constexpr wire::Scalar kPeerScalar = wire::Scalar::kFloat;
#endif

/* Hello: the reply names what this build is. */
void check_hello(Link& k, const Target& target) {
    wire::Message m = make(wire::MsgType::kHelloRequest);
    k.send(m);
    wire::Message r;
    const bool got = k.recv(&r, 2000 * g_patience);
    expect(got && r.type == wire::MsgType::kHelloReply, "hello -> hello reply");
    if (!got) {
        return;
    }
    const wire::HelloReply& h = r.body.hello_reply;
    expect(h.protocol_version == wire::kProtocolVersion, "protocol version");
    g_compare = h.scalar == static_cast<std::uint8_t>(kPeerScalar);
    std::printf("     scalar %u (%s the peer's: commands %scompared bit for bit)\n", h.scalar,
                g_compare ? "=" : "!=", g_compare ? "" : "not ");
    expect(h.ts_us == 10000u, "Ts = 10 ms (the paper's gains)");
    expect(h.cycle_hz == target.cycle_hz, "cycle counter frequency");
    expect(h.config_hash == wire::config_hash(crane_servo_gains_d),
           "config hash = FNV-1a of the gains header the firmware was built from");
    expect(std::strncmp(h.board, target.board, sizeof h.board) == 0, "board name");
    expect(std::fabs(h.resolution[0] - 6.283185307179586 * 37.5e-3 / 4096.0) < 1e-9,
           "travel resolution: 4096 counts/rev on a 37.5 mm pulley");
}

std::uint8_t ack_status(Link& k, wire::Message& m) {
    const std::uint16_t seq = k.writer.next_seq();
    k.send(m);
    wire::Message r;
    if (!k.recv(&r, 2000 * g_patience) || r.type != wire::MsgType::kAck || r.body.ack.acked_seq != seq ||
        r.body.ack.acked_type != static_cast<std::uint8_t>(m.type)) {
        return 0xFF;
    }
    return r.body.ack.status;
}

wire::Message reset_msg(float x0, float l0, wire::Pacing pacing) {
    wire::Message m = make(wire::MsgType::kReset);
    m.body.reset.x0 = x0;
    m.body.reset.l0 = l0;
    m.body.reset.watchdog_us = 0u; /* 1.5 Ts */
    m.body.reset.pacing = static_cast<std::uint8_t>(pacing);
    return m;
}

wire::Message move_msg(float x, float l, std::uint8_t zone) {
    wire::Message m = make(wire::MsgType::kStartMove);
    m.body.start_move.x_target = x;
    m.body.start_move.l_target = l;
    m.body.start_move.hoist_zone = zone;
    return m;
}

/* One measurement -> one command, equal bit for bit to the twin's step. */
bool step_matches(Link& k, Twin& twin, const std::int32_t c[3], wire::Message* out = nullptr) {
    wire::Message m = measurement(c[0], c[1], c[2]);
    const std::uint16_t seq = k.writer.next_seq();
    k.send(m);
    float u[2];
    twin.step(c, u);
    wire::Message r;
    if (!k.recv(&r, 2000 * g_patience) || r.type != wire::MsgType::kCommand || r.body.command.echo_seq != seq) {
        return false;
    }
    if (out != nullptr) {
        *out = r;
    }
    return !g_compare ||
           (bits(r.body.command.u[0]) == bits(u[0]) && bits(r.body.command.u[1]) == bits(u[1]));
}

void run_session(Link& k, const Target& target) {
    g_patience = target.patience;
    Twin twin;
    if (fw::configure() != 0) {
        expect(false, "in-process configuration");
        return;
    }
    check_hello(k, target);
    /* Lockstep with a 2 s watchdog for the exchanges (a loaded host must not trip it). */
    wire::Message m = reset_msg(0.05f, 0.25f, wire::Pacing::kLockstep);
    m.body.reset.watchdog_us = 2000000u;
    expect(ack_status(k, m) == 0u, "reset (x0 0.05, l0 0.25, lockstep) acked 0");
    twin.reset(0.05f, 0.25f);
    m = move_msg(0.5f, 0.05f, 0u);
    expect(ack_status(k, m) == 0u, "start move (0.5, 0.05, accelerating) acked 0");
    fw::start_move(fw::position_from_float(0.5f), fw::position_from_float(0.05f), 0u);
    m = move_msg(0.5f, 0.05f, 0u);
    expect(ack_status(k, m) == 5u, "a second start move while moving: CS_ERR_BUSY");

    /* Ten samples of a crane that has not moved yet (and a swing encoder flickering by one
     * count): the controller pushes the trolley towards the target. */
    bool all = true;
    wire::Message cmd{};
    for (std::int32_t i = 0; i < 10; ++i) {
        const std::int32_t c[3] = {0, 0, i % 2};
        all = step_matches(k, twin, c, &cmd) && all;
    }
    expect(all, "10 measurements -> 10 commands, bit-identical to the in-process step");
    std::printf("     command: u = %g %g V, status %u, phase %u, flags 0x%x, faults 0x%x, step %u cycles\n",
                static_cast<double>(cmd.body.command.u[0]), static_cast<double>(cmd.body.command.u[1]),
                cmd.body.command.status, cmd.body.command.phase, cmd.body.command.flags,
                static_cast<unsigned>(cmd.body.command.faults),
                static_cast<unsigned>(cmd.body.command.step_cycles));
    expect(cmd.body.command.status == 0u && cmd.body.command.phase == 1u &&
               cmd.body.command.u[0] > 0.0f && (cmd.body.command.flags & 4u) != 0u,
           "command: status ok, motion phase, moving, travel voltage > 0");

    /* A corrupt frame: one bit flipped in a measurement -> no reply, no step. */
    {
        wire::Message bad = measurement(33, -11, 1);
        std::uint8_t frame[wire::kMaxEncodedFrame];
        const std::size_t n = k.writer.write(bad, frame, sizeof frame);
        frame[n / 2] ^= 0x10u;
        if (frame[n / 2] == 0u) {
            frame[n / 2] = 0x01u;
        }
        k.send_bytes(frame, n);
        wire::Message r;
        expect(!k.recv(&r, 5), "corrupt measurement: no reply");
        const std::int32_t c[3] = {33, -11, 1};
        expect(step_matches(k, twin, c), "next valid measurement = the next step (no step was lost or added)");
    }

    /* A retransmission: the same bytes again -> the same command, no second step. */
    {
        wire::Message mm = measurement(36, -12, 0);
        std::uint8_t frame[wire::kMaxEncodedFrame];
        const std::size_t n = k.send(mm, frame);
        const std::int32_t c[3] = {36, -12, 0};
        float u[2];
        twin.step(c, u);
        wire::Message r1, r2;
        const bool got1 = k.recv(&r1, 2000 * g_patience);
        k.send_bytes(frame, n);
        const bool got2 = k.recv(&r2, 2000 * g_patience);
        expect(got1 && got2 && (!g_compare || bits(r1.body.command.u[0]) == bits(u[0])) &&
                   bits(r2.body.command.u[0]) == bits(r1.body.command.u[0]) &&
                   bits(r2.body.command.u[1]) == bits(r1.body.command.u[1]) &&
                   r2.body.command.echo_seq == r1.body.command.echo_seq,
               "retransmitted measurement -> the same command");
        const std::int32_t c2[3] = {39, -13, 0};
        expect(step_matches(k, twin, c2), "... and the controller stepped once");
    }

    /* A stale frame (issue 24): a measurement older than the newest one, and an old Reset,
     * arriving late -> answered with status 0x43, nothing done: the next step is the twin's. */
    {
        const std::int32_t c[3] = {42, -14, 0};
        wire::Message mm = measurement(c[0], c[1], c[2]);
        std::uint8_t frame[wire::kMaxEncodedFrame];
        const std::uint16_t old_seq = k.writer.next_seq();
        const std::size_t n = k.send(mm, frame);
        float u[2];
        twin.step(c, u);
        wire::Message r;
        expect(k.recv(&r, 2000 * g_patience) && r.body.command.echo_seq == old_seq,
               "measurement answered");
        const std::int32_t c2[3] = {45, -15, 0};
        expect(step_matches(k, twin, c2), "the next one stepped");
        k.send_bytes(frame, n); /* the first again, now older than the newest */
        expect(k.recv(&r, 2000 * g_patience) && r.type == wire::MsgType::kCommand &&
                   r.body.command.echo_seq == old_seq && r.body.command.status == fw::kStatusStale &&
                   r.body.command.u[0] == 0.0f && r.body.command.u[1] == 0.0f,
               "an older measurement -> a Command with status 0x43 (stale), 0 V, echoing it");
        wire::Message rs = reset_msg(0.0f, 0.0f, wire::Pacing::kLockstep);
        std::uint8_t reset_frame[wire::kMaxEncodedFrame];
        const std::uint16_t reset_seq = k.writer.next_seq();
        const std::size_t rn = k.writer.write(rs, reset_frame, sizeof reset_frame);
        const std::int32_t c3[3] = {48, -16, 0};
        expect(step_matches(k, twin, c3), "a Reset numbered but not yet sent: the step goes on");
        k.send_bytes(reset_frame, rn); /* the Reset arrives after the newer measurement */
        expect(k.recv(&r, 2000 * g_patience) && r.type == wire::MsgType::kAck &&
                   r.body.ack.acked_seq == reset_seq && r.body.ack.status == fw::kStatusStale,
               "an older Reset -> Ack status 0x43, not executed");
        const std::int32_t c4[3] = {51, -17, 0};
        expect(step_matches(k, twin, c4), "... neither stepped nor reset the controller");
    }

    /* The cut link, in real time with the default watchdog (1.5 Ts): a fresh reset, one
     * measurement, then nothing. */
    m = reset_msg(0.05f, 0.25f, wire::Pacing::kRealTime);
    expect(ack_status(k, m) == 0u, "reset (real time, watchdog 1.5 Ts) acked 0");
    twin.reset(0.05f, 0.25f);
    {
        const std::int32_t c[3] = {0, 0, 0};
        wire::Message last;
        const double t0 = now_ms(); /* the firmware cannot get it earlier than this */
        expect(step_matches(k, twin, c, &last), "last measurement before the cut");
        std::printf("     round trip of the last measurement: %.2f ms\n", now_ms() - t0);
        wire::Message r;
        const bool got = k.recv(&r, target.wall_clock ? 500 : 20000);
        const double dt = now_ms() - t0;
        std::printf("     watchdog trip %.2f ms after the last measurement was sent (Ts 10 ms)\n", dt);
        expect(got && r.type == wire::MsgType::kTelemetry &&
                   r.body.telemetry.reason == wire::kTelemetryFault &&
                   (r.body.telemetry.faults & wire::kFaultLinkWatchdog) != 0u &&
                   r.body.telemetry.watchdog_trips == 1u,
               "cut link: unsolicited telemetry with the link fault");
        /* 1.5 Ts is the firmware's deadline; up to 1 Ts more for waking up and the pipe on a
         * loaded, shared host (measured: about 15.1 ms). */
        if (target.wall_clock) {
            expect(dt >= 15.0 && dt <= 25.0, "the trip comes 1.5 samples after the last measurement");
        }
        const wire::LinkCounters& lc = r.body.telemetry.link;
        expect(lc.crc_errors + lc.cobs_errors + lc.oversize + lc.malformed == 1u,
               "telemetry counts the one corrupt frame");
        const std::int32_t c2[3] = {45, -15, 0};
        wire::Message mm = measurement(c2[0], c2[1], c2[2]);
        k.send(mm);
        expect(k.recv(&r, 2000 * g_patience) && r.type == wire::MsgType::kCommand && r.body.command.u[0] == 0.0f &&
                   r.body.command.u[1] == 0.0f && r.body.command.status == 7u &&
                   (r.body.command.faults & wire::kFaultLinkWatchdog) != 0u,
               "after the trip: 0 V, CS_FAULT, the link fault (latched)");
        m = move_msg(0.05f, 0.25f, 1u);
        expect(ack_status(k, m) == wire::kAckLinkFault, "a move is refused while the fault holds");
    }
    /* Only a reset clears it; lockstep with the watchdog off from here. */
    m = reset_msg(0.05f, 0.25f, wire::Pacing::kLockstep);
    m.body.reset.watchdog_us = 0xFFFFFFFFu;
    expect(ack_status(k, m) == 0u, "reset acked");
    twin.reset(0.05f, 0.25f);
    {
        const std::int32_t c[3] = {0, 0, 0};
        wire::Message r;
        expect(step_matches(k, twin, c, &r) && (r.body.command.faults & wire::kFaultLinkWatchdog) == 0u &&
                   r.body.command.status == 0u,
               "after the reset: stepping again, no fault");
        wire::Message none;
        expect(!k.recv(&none, 40), "watchdog disabled (watchdog_us = 0xFFFFFFFF): no trip in 4 Ts");
    }
    /* A swing of 1000 counts (1.53 rad, beyond swing_limit 0.35 rad): the controller's own
     * check faults; 0 V, the fault bits, one unasked telemetry. */
    {
        wire::Message mm = measurement(0, 0, 1000);
        k.send(mm);
        wire::Message r, t;
        t.type = wire::MsgType::kHelloRequest;
        const bool got = k.recv(&r, 2000 * g_patience) && k.recv(&t, 2000 * g_patience);
        expect(got && r.type == wire::MsgType::kCommand && r.body.command.status == 7u &&
                   r.body.command.u[0] == 0.0f && (r.body.command.faults & 0x104u) == 0x104u,
               "swing beyond the limit: CS_FAULT, 0 V, CS_FAULT_SWING_ANGLE | FW_FAULT_CONTROLLER");
        expect(got && t.type == wire::MsgType::kTelemetry && t.body.telemetry.reason == wire::kTelemetryFault &&
                   t.body.telemetry.steps == 2u,
               "... one unasked telemetry (reason fault; 2 steps since the reset)");
        m = reset_msg(0.05f, 0.25f, wire::Pacing::kLockstep);
        m.body.reset.watchdog_us = 0xFFFFFFFFu;
        expect(ack_status(k, m) == 0u, "reset acked");
        twin.reset(0.05f, 0.25f);
        const std::int32_t c[3] = {1, 1, 1};
        expect(step_matches(k, twin, c, &r) && r.body.command.status == 0u && r.body.command.faults == 0u,
               "the reset cleared it");
    }
    const auto& st = k.reader.stats();
    std::printf("     peer's reader: %u frames, %u discarded\n", st.frames_ok, st.resyncs());
    expect(st.resyncs() == 0u, "board -> host: every frame arrived intact (no boot text on the link)");
}

int run_stdio(const char* fw) {
    int to_fw[2], from_fw[2];
    if (pipe(to_fw) != 0 || pipe(from_fw) != 0) {
        std::perror("pipe");
        return 2;
    }
    signal(SIGPIPE, SIG_IGN);
    Link k;
    k.pid = spawn(fw, "stdio", to_fw[0], from_fw[1]);
    close(to_fw[0]);
    close(from_fw[1]);
    k.wfd = to_fw[1];
    k.rfd = from_fw[0];
    run_session(k, Target{"posix", 1000000000u, true});
    close(k.wfd);
    const int rc = wait_exit(k.pid, 3000);
    expect(rc == 0, "end of input -> the firmware exits 0");
    return g_failures == 0 ? 0 : 1;
}

int run_pty(const char* fw) {
    char path_file[] = "/tmp/hil_peer_XXXXXX";
    const int tmp = mkstemp(path_file);
    if (tmp < 0) {
        return 2;
    }
    close(tmp);
    unlink(path_file);
    const std::string link = std::string("pty:") + path_file;
    Link k;
    k.pid = spawn(fw, link.c_str(), -1, -1);
    char path[256] = {0};
    for (int i = 0; i < 500 && path[0] == '\0'; ++i) {
        FILE* f = std::fopen(path_file, "r");
        if (f != nullptr) {
            if (std::fgets(path, sizeof path, f) == nullptr) {
                path[0] = '\0';
            }
            std::fclose(f);
        } else {
            usleep(2000);
        }
    }
    unlink(path_file);
    path[std::strcspn(path, "\n")] = '\0';
    expect(std::strncmp(path, "/dev/pts/", 9) == 0, "the firmware published its pty path");
    const int fd = open(path, O_RDWR | O_NOCTTY);
    termios t;
    if (fd < 0 || tcgetattr(fd, &t) != 0) {
        expect(false, "open the pty");
        kill(k.pid, SIGKILL);
        return 1;
    }
    cfmakeraw(&t);
    tcsetattr(fd, TCSANOW, &t);
    k.rfd = k.wfd = fd;
    check_hello(k, Target{"posix", 1000000000u, true});
    if (fw::configure() != 0) {
        return 1;
    }
    Twin twin;
    wire::Message m = reset_msg(0.05f, 0.25f, wire::Pacing::kLockstep);
    expect(ack_status(k, m) == 0u, "reset acked");
    twin.reset(0.05f, 0.25f);
    const std::int32_t c[3] = {100, -50, 3};
    expect(step_matches(k, twin, c), "one measurement -> the in-process command (holding)");
    close(fd);
    expect(wait_exit(k.pid, 3000) == 0, "the host closes the pty -> the firmware exits 0");
    return g_failures == 0 ? 0 : 1;
}

/* QEMU: the peer listens on 127.0.0.1 (an ephemeral port, no race for it), QEMU connects its
 * UART0 to it as a client (-serial tcp:127.0.0.1:PORT); the firmware is asked for HIL mode by
 * the semihosting argument --hil. icount: -icount shift=0 (virtual time, no timing check). */
int run_qemu(const char* qemu, const char* machine, const char* elf, bool icount) {
    const int ls = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (ls < 0 || bind(ls, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || listen(ls, 1) != 0 ||
        getsockname(ls, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
        std::perror("hil_peer: listen");
        return 2;
    }
    /* nodelay: QEMU writes the UART byte by byte; without it Nagle holds them back. */
    const std::string serial =
        "tcp:127.0.0.1:" + std::to_string(ntohs(a.sin_port)) + ",nodelay=on";
    const pid_t pid = fork();
    if (pid == 0) {
        close(ls);
        const char* args[] = {qemu, "-M", machine, "-nographic", "-monitor", "none",
                              "-serial", serial.c_str(), "-semihosting-config",
                              "enable=on,target=native,arg=crane_servo_fw,arg=--hil",
                              "-kernel", elf, icount ? "-icount" : nullptr, "shift=0", nullptr};
        execvp(qemu, const_cast<char* const*>(args));
        std::perror("hil_peer: exec qemu");
        _exit(127);
    }
    pollfd p{ls, POLLIN, 0};
    if (poll(&p, 1, 10000) <= 0) {
        expect(false, "QEMU connected its UART within 10 s");
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
        return 1;
    }
    Link k;
    k.pid = pid;
    k.rfd = k.wfd = accept(ls, nullptr, nullptr);
    close(ls);
    const double t0 = now_ms();
    run_session(k, Target{machine, 25000000u, !icount, 10.0});
    std::printf("     session under QEMU: %.0f ms\n", now_ms() - t0);
    close(k.rfd);
    kill(pid, SIGTERM); /* a UART never hangs up: the host ends the run */
    wait_exit(pid, 5000);
    return g_failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
    alarm(60);
    int rc = 2;
    if (argc == 3 && std::strcmp(argv[2], "pty") == 0) {
        rc = run_pty(argv[1]);
    } else if (argc == 3 && std::strcmp(argv[2], "stdio") == 0) {
        rc = run_stdio(argv[1]);
    } else if (argc >= 5 && std::strcmp(argv[1], "--qemu") == 0) {
        rc = run_qemu(argv[2], argv[3], argv[4], argc > 5 && std::strcmp(argv[5], "icount") == 0);
    } else {
        std::fprintf(stderr, "usage: hil_peer <crane_servo_fw> stdio|pty\n"
                             "       hil_peer --qemu <qemu-system-arm> <machine> <elf> [icount]\n");
        return 2;
    }
    std::printf("hil_peer %s: %s\n", argv[argc - 1], rc == 0 ? "ok" : "FAILED");
    return rc;
}
