// The simulator's use of common's SOCK_SEQPACKET plumbing (soi/common/core/packet_socket.hpp),
// and the packet size limits of its control socket.
#pragma once

#include <cstddef>

#include "soi/common/core/packet_socket.hpp"

namespace soi::sim {

using soi::MakeSharedBuffer;
using soi::Packet;
using soi::ReceivePacket;
using soi::SendPacket;
using soi::UniqueFd;

// Largest request packet the simulator reads; longer ones are answered ERROR_CODE_TOO_LARGE.
inline constexpr std::size_t kMaxRequestBytes = std::size_t{64} * 1024;
// Largest reply or event packet (images travel in shared memory, not in packets).
inline constexpr std::size_t kMaxReplyBytes = std::size_t{1024} * 1024;

}  // namespace soi::sim
