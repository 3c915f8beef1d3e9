// hal::Gamepad over libusb-1.0: asynchronous interrupt IN transfers and hot-plug.
#include "soi/cart/gamepad/usb_gamepad.hpp"

#include <libusb.h>
#include <sys/time.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <string>

namespace soi::cart::gamepad {

namespace {

std::string Ids(std::uint16_t v, std::uint16_t p) {
  char b[16];
  const int n = std::snprintf(b, sizeof(b), "%04x:%04x", v, p);
  return n > 0 ? std::string(b) : std::string();
}

std::string UsbError(int rc) {
  return std::string(libusb_error_name(rc)) + " (" + libusb_strerror(rc) + ")";
}

struct ContextCloser {
  void operator()(libusb_context* c) const { libusb_exit(c); }
};
struct HandleCloser {
  void operator()(libusb_device_handle* h) const { libusb_close(h); }
};
struct TransferFree {
  void operator()(libusb_transfer* t) const { libusb_free_transfer(t); }
};
struct ConfigFree {
  void operator()(libusb_config_descriptor* c) const { libusb_free_config_descriptor(c); }
};
using ContextPtr = std::unique_ptr<libusb_context, ContextCloser>;
using HandlePtr = std::unique_ptr<libusb_device_handle, HandleCloser>;
using TransferPtr = std::unique_ptr<libusb_transfer, TransferFree>;
using ConfigPtr = std::unique_ptr<libusb_config_descriptor, ConfigFree>;

// Two transfers in flight, so a report is never missed while the other one is resubmitted.
constexpr int kTransfers = 2;
// Consecutive failed transfers (not NO_DEVICE) before the pad is closed and re-opened.
constexpr int kMaxTransferErrors = 10;

class UsbGamepad final : public hal::Gamepad {
 public:
  UsbGamepad(UsbGamepadOptions options, Clock& clock) : o_(options), clock_(clock) {}
  ~UsbGamepad() override { Shutdown(); }

  std::string name() const override { return "usb:" + Ids(o_.vendor_id, o_.product_id); }

  Status Poll(hal::GamepadState* state) override {
    SOI_RETURN_IF_ERROR(RequireActive("poll"));
    timeval zero{0, 0};
    const int rc = libusb_handle_events_timeout_completed(ctx_.get(), &zero, nullptr);
    if (rc != 0 && rc != LIBUSB_ERROR_INTERRUPTED)
      return IoError(name() + ": libusb event handling: " + UsbError(rc));
    if (handle_ && (left_ || transfer_errors_ >= kMaxTransferErrors)) {
      CloseDevice();
      MarkDisconnected();
    }
    const std::int64_t now = clock_.NowNs();
    if (!handle_ && (arrived_ || (!hotplug_ && now >= next_reopen_ns_))) {
      arrived_ = false;
      next_reopen_ns_ = now + std::int64_t{o_.reopen_ms} * kNanosPerMilli;
      // A failed open leaves the pad disconnected; the next arrival or period tries again.
      if (OpenDevice().ok() && !SubmitAll().ok()) {
        CloseDevice();
        MarkDisconnected();
      }
    }
    *state = state_;
    return Status::Ok();
  }

 protected:
  Status OnConfigure() override {
    SOI_RETURN_IF_ERROR(o_.Validate());
    libusb_context* raw = nullptr;
    if (const int rc = libusb_init(&raw); rc != 0)
      return Unavailable("libusb_init: " + UsbError(rc));
    ctx_.reset(raw);
    if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) {
      const int rc = libusb_hotplug_register_callback(
          ctx_.get(),
          static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED |
                                            LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
          LIBUSB_HOTPLUG_NO_FLAGS, o_.vendor_id, o_.product_id, LIBUSB_HOTPLUG_MATCH_ANY,
          &UsbGamepad::OnHotplug, this, &hotplug_handle_);
      hotplug_ = rc == LIBUSB_SUCCESS;
    }
    Status open = OpenDevice();
    if (!open.ok() && o_.required) {
      Shutdown();
      return open;
    }
    return Status::Ok();
  }

  Status OnActivate() override {
    state_ = {};
    if (handle_) {
      Status s = SubmitAll();
      if (!s.ok()) {
        CloseDevice();
        if (o_.required) return s;
      } else {
        state_.connected = true;
      }
    }
    state_.stamp_ns = clock_.NowNs();
    next_reopen_ns_ = state_.stamp_ns;
    return Status::Ok();
  }

  Status OnDeactivate() override {
    CancelAll();
    state_.deadman = false;
    return Status::Ok();
  }

  Status OnCleanup() override {
    Shutdown();
    return Status::Ok();
  }

 private:
  static int LIBUSB_CALL OnHotplug(libusb_context*, libusb_device* dev, libusb_hotplug_event ev,
                                   void* self_ptr) {
    // Runs inside libusb_handle_events_*, i.e. on the Poll thread. Only flags are set here:
    // libusb does not allow every call from inside a hot-plug callback.
    auto* self = static_cast<UsbGamepad*>(self_ptr);
    if (ev == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED) self->arrived_ = true;
    if (ev == LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT && self->handle_ &&
        libusb_get_device(self->handle_.get()) == dev)
      self->left_ = true;
    return 0;  // stay registered
  }

  static void LIBUSB_CALL OnTransfer(libusb_transfer* t) {
    // Runs inside libusb_handle_events_* on the Poll thread (or in CancelAll's wait).
    auto* self = static_cast<UsbGamepad*>(t->user_data);
    self->Completed(t);
  }

  void Completed(libusb_transfer* t) {
    --in_flight_;
    switch (t->status) {
      case LIBUSB_TRANSFER_COMPLETED: {
        transfer_errors_ = 0;
        auto r = ParseXbox360Report(
            std::span<const std::uint8_t>(t->buffer, static_cast<std::size_t>(t->actual_length)));
        if (r.ok()) {
          state_ = ToGamepadState(*r, o_.mapping, clock_.NowNs());
        } else {
          ++other_reports_;  // LED and rumble status messages share the endpoint
        }
        break;
      }
      case LIBUSB_TRANSFER_NO_DEVICE: left_ = true; return;
      case LIBUSB_TRANSFER_CANCELLED: return;
      default: ++transfer_errors_; break;  // error, stall, overflow, timeout: try again
    }
    if (cancelling_ || left_ || transfer_errors_ >= kMaxTransferErrors) return;
    if (libusb_submit_transfer(t) == 0) {
      ++in_flight_;
    } else {
      ++transfer_errors_;
    }
  }

  Status OpenDevice() {
    HandlePtr h(libusb_open_device_with_vid_pid(ctx_.get(), o_.vendor_id, o_.product_id));
    if (!h) {
      return NotFound("no " + Ids(o_.vendor_id, o_.product_id) +
                      " on the USB bus (or no permission to open it); " + ListDevices());
    }
    libusb_set_auto_detach_kernel_driver(h.get(), 1);  // unsupported off Linux: then no-op
    if (const int rc = libusb_claim_interface(h.get(), o_.interface_number); rc != 0) {
      return Unavailable("claiming interface " + std::to_string(o_.interface_number) + ": " +
                         UsbError(rc));
    }
    const Result<unsigned char> ep = FindEndpoint(h.get());
    if (!ep.ok()) {
      libusb_release_interface(h.get(), o_.interface_number);
      return ep.status();
    }
    endpoint_ = *ep;
    handle_ = std::move(h);
    left_ = false;
    transfer_errors_ = 0;
    return Status::Ok();
  }

  Result<unsigned char> FindEndpoint(libusb_device_handle* h) const {
    libusb_config_descriptor* raw = nullptr;
    if (const int rc = libusb_get_active_config_descriptor(libusb_get_device(h), &raw); rc != 0)
      return IoError("reading the configuration descriptor: " + UsbError(rc));
    ConfigPtr config(raw);
    for (int i = 0; i < config->bNumInterfaces; ++i) {
      const libusb_interface& itf = config->interface[i];
      for (int a = 0; a < itf.num_altsetting; ++a) {
        const libusb_interface_descriptor& d = itf.altsetting[a];
        if (d.bInterfaceNumber != o_.interface_number) continue;
        for (int e = 0; e < d.bNumEndpoints; ++e) {
          const libusb_endpoint_descriptor& ed = d.endpoint[e];
          if ((ed.bEndpointAddress & LIBUSB_ENDPOINT_DIR_MASK) == LIBUSB_ENDPOINT_IN &&
              (ed.bmAttributes & LIBUSB_TRANSFER_TYPE_MASK) == LIBUSB_TRANSFER_TYPE_INTERRUPT)
            return ed.bEndpointAddress;
        }
      }
    }
    return NotFound("interface " + std::to_string(o_.interface_number) +
                    " has no interrupt IN endpoint (not an Xbox 360 class pad?)");
  }

  std::string ListDevices() const {
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx_.get(), &list);
    if (n < 0) return "listing devices: " + UsbError(static_cast<int>(n));
    std::string out;
    for (ssize_t i = 0; i < n; ++i) {
      libusb_device_descriptor d{};
      if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
      out += (out.empty() ? "" : ", ") + Ids(d.idVendor, d.idProduct);
    }
    libusb_free_device_list(list, 1);
    return out.empty() ? "no USB devices visible" : "devices here: " + out;
  }

  Status SubmitAll() {
    cancelling_ = false;
    for (std::size_t i = 0; i < transfers_.size(); ++i) {
      TransferPtr& t = transfers_[i];
      if (!t) t.reset(libusb_alloc_transfer(0));
      if (!t) return Internal("libusb_alloc_transfer failed");
      libusb_fill_interrupt_transfer(t.get(), handle_.get(), endpoint_, buffers_[i].data(),
                                     static_cast<int>(kBufferBytes), &UsbGamepad::OnTransfer, this,
                                     0);
      if (const int rc = libusb_submit_transfer(t.get()); rc != 0)
        return IoError("submitting an interrupt transfer: " + UsbError(rc));
      ++in_flight_;
    }
    return Status::Ok();
  }

  // Cancels the transfers and runs libusb's events until their callbacks have run (at most 1 s:
  // a dead host controller must not hang Deactivate), so they can be freed.
  void CancelAll() {
    cancelling_ = true;
    for (TransferPtr& t : transfers_)
      if (t) libusb_cancel_transfer(t.get());
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    while (in_flight_ > 0 && std::chrono::steady_clock::now() < deadline) {
      timeval tv{0, 10000};
      libusb_handle_events_timeout_completed(ctx_.get(), &tv, nullptr);
    }
    in_flight_ = 0;
  }

  void CloseDevice() {
    if (!handle_) return;
    CancelAll();
    libusb_release_interface(handle_.get(), o_.interface_number);
    handle_.reset();
  }

  void MarkDisconnected() {
    state_ = {};
    state_.stamp_ns = clock_.NowNs();
  }

  void Shutdown() {
    CloseDevice();
    for (TransferPtr& t : transfers_) t.reset();
    if (ctx_ && hotplug_) libusb_hotplug_deregister_callback(ctx_.get(), hotplug_handle_);
    hotplug_ = false;
    ctx_.reset();
  }

  static constexpr std::size_t kBufferBytes = 32;  // > 20: a longer message is seen, then refused

  UsbGamepadOptions o_;
  Clock& clock_;
  ContextPtr ctx_;
  HandlePtr handle_;
  unsigned char endpoint_ = 0;
  bool hotplug_ = false;
  libusb_hotplug_callback_handle hotplug_handle_ = 0;
  std::array<TransferPtr, kTransfers> transfers_{};
  std::array<std::array<unsigned char, kBufferBytes>, kTransfers> buffers_{};
  int in_flight_ = 0;
  bool cancelling_ = false;
  bool arrived_ = false, left_ = false;
  int transfer_errors_ = 0;
  std::uint64_t other_reports_ = 0;
  std::int64_t next_reopen_ns_ = 0;
  hal::GamepadState state_;
};

}  // namespace

bool UsbGamepadAvailable() {
  return true;
}

Result<std::unique_ptr<hal::Gamepad>> CreateUsbGamepad(const UsbGamepadOptions& options,
                                                       Clock& clock) {
  SOI_RETURN_IF_ERROR(options.Validate());
  return std::unique_ptr<hal::Gamepad>(new UsbGamepad(options, clock));
}

}  // namespace soi::cart::gamepad
